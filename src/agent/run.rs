//! A whole training run as tables: the learning curve, every finished episode, checkpoints (weights
//! and observation statistics) — what `mwm-pipe train` writes and the `train` stage caches.

use super::params::{ConfigError, PpoConfig};
use super::ppo::{Trainer, UpdateStats};
use crate::progress::Progress;
use crate::schemas::train::{Checkpoints, Curve, Episodes, ObsRms};
use crate::snapshot::{Reader, SnapshotError, Writer};
use crate::table::{Table, TableError};
use std::path::Path;
use std::time::Instant;

/// The tables of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRun {
    /// One row per update (§D.4 logging).
    pub curve: Table,
    /// One row per finished training episode: the global step it ended at, length, return, success.
    pub episodes: Table,
    /// One row per (checkpoint, parameter tensor): weights in the shared flat layout's order.
    pub checkpoints: Table,
    /// One row per checkpoint: the observation normaliser's running statistics.
    pub obs_rms: Table,
    /// Wall-clock throughput (not part of any table, so tables stay deterministic).
    pub steps_per_s: f64,
}

/// Version and provenance written into every table's metadata.
pub fn provenance(config: &PpoConfig) -> Vec<(String, String)> {
    let mut m = vec![
        (
            "mwm_pipe.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("mwm_pipe.git".to_string(), env!("MWM_GIT_REV").to_string()),
        ("seed".to_string(), config.params.seed.to_string()),
    ];
    m.extend(
        super::params::TrainParams::from_config(config)
            .to_pairs()
            .into_iter()
            .map(|(k, v)| (format!("param.{k}"), v)),
    );
    m
}

#[derive(Default)]
struct Columns {
    curve: Vec<UpdateStats>,
    ep_step: Vec<u64>,
    ep_len: Vec<u32>,
    ep_ret: Vec<f64>,
    ep_success: Vec<bool>,
    ck_update: Vec<u64>,
    ck_steps: Vec<u64>,
    ck_param: Vec<String>,
    ck_shape: Vec<Vec<u64>>,
    ck_values: Vec<Vec<f32>>,
    rms_update: Vec<u64>,
    rms_steps: Vec<u64>,
    rms_mean: Vec<Vec<f64>>,
    rms_var: Vec<Vec<f64>>,
    rms_count: Vec<f64>,
}

const SNAPSHOT_MAGIC: &[u8; 8] = b"MWMTRN01";
/// How often the train stage snapshots: at a checkpoint update once this long has passed.
pub const SNAPSHOT_EVERY: std::time::Duration = std::time::Duration::from_secs(2);

fn config_digest(config: &PpoConfig) -> Vec<u8> {
    let text: String = super::params::TrainParams::from_config(config)
        .to_pairs()
        .iter()
        .map(|(k, v)| format!("{k}={v}\n"))
        .collect();
    blake3::hash(text.as_bytes()).as_bytes().to_vec()
}

impl Columns {
    fn save(&self, w: &mut Writer) {
        let c = &self.curve;
        w.u64(c.len() as u64);
        for s in c {
            w.u64(s.update as u64);
            w.u64(s.env_steps);
            w.u64(s.episodes as u64);
            w.f64s(&[
                s.mean_episode_length,
                s.success_rate,
                s.policy_loss,
                s.value_loss,
                s.entropy,
                s.aux_loss,
                s.approx_kl,
                s.clip_fraction,
                s.grad_norm,
            ]);
        }
        w.u64s(&self.ep_step);
        w.u32s(&self.ep_len);
        w.f64s(&self.ep_ret);
        w.u32s(
            &self
                .ep_success
                .iter()
                .map(|&b| u32::from(b))
                .collect::<Vec<_>>(),
        );
        w.u64s(&self.ck_update);
        w.u64s(&self.ck_steps);
        w.u64(self.ck_param.len() as u64);
        for (p, (shape, values)) in self
            .ck_param
            .iter()
            .zip(self.ck_shape.iter().zip(&self.ck_values))
        {
            w.bytes(p.as_bytes());
            w.u64s(shape);
            w.f32s(values);
        }
        w.u64s(&self.rms_update);
        w.u64s(&self.rms_steps);
        w.u64(self.rms_mean.len() as u64);
        for (m, v) in self.rms_mean.iter().zip(&self.rms_var) {
            w.f64s(m);
            w.f64s(v);
        }
        w.f64s(&self.rms_count);
    }

    fn load(r: &mut Reader) -> Result<Columns, SnapshotError> {
        let mut c = Columns::default();
        for _ in 0..r.u64()? {
            let (update, env_steps, episodes) = (r.u64()?, r.u64()?, r.u64()?);
            let mut f = [0.0; 9];
            r.f64s_into(&mut f)?;
            c.curve.push(UpdateStats {
                update: update as usize,
                env_steps,
                episodes: episodes as usize,
                mean_episode_length: f[0],
                success_rate: f[1],
                policy_loss: f[2],
                value_loss: f[3],
                entropy: f[4],
                aux_loss: f[5],
                approx_kl: f[6],
                clip_fraction: f[7],
                grad_norm: f[8],
            });
        }
        c.ep_step = r.u64s()?;
        c.ep_len = r.u32s()?;
        c.ep_ret = r.f64s()?;
        c.ep_success = r.u32s()?.into_iter().map(|b| b != 0).collect();
        c.ck_update = r.u64s()?;
        c.ck_steps = r.u64s()?;
        for _ in 0..r.u64()? {
            c.ck_param.push(
                String::from_utf8(r.bytes()?)
                    .map_err(|_| SnapshotError("parameter name".into()))?,
            );
            c.ck_shape.push(r.u64s()?);
            c.ck_values.push(r.f32s()?);
        }
        c.rms_update = r.u64s()?;
        c.rms_steps = r.u64s()?;
        for _ in 0..r.u64()? {
            c.rms_mean.push(r.f64s()?);
            c.rms_var.push(r.f64s()?);
        }
        c.rms_count = r.f64s()?;
        Ok(c)
    }

    fn checkpoint(&mut self, t: &Trainer, update: usize) {
        let layout = t.config.model_spec().layout();
        for e in &layout.entries {
            self.ck_update.push(update as u64);
            self.ck_steps.push(t.env_steps());
            self.ck_param.push(e.name.clone());
            self.ck_shape
                .push(e.shape.iter().map(|&s| s as u64).collect());
            self.ck_values
                .push(t.params[e.offset..e.offset + e.len].to_vec());
        }
        let rms = &t.normalizer().obs_rms;
        self.rms_update.push(update as u64);
        self.rms_steps.push(t.env_steps());
        self.rms_mean.push(rms.mean.clone());
        self.rms_var.push(rms.var.clone());
        self.rms_count.push(rms.count);
    }
}

/// Trains one agent from scratch, reporting progress in env steps.
pub fn train(config: &PpoConfig, progress: &mut dyn Progress) -> Result<TrainRun, ConfigError> {
    train_resumable(config, None, SNAPSHOT_EVERY, progress)
}

/// What a snapshot in the work folder offers.
enum Resume {
    /// None there: start from scratch.
    Fresh,
    Resumed(Box<Columns>),
    /// One there that cannot be used (why, for a warning); training starts over.
    Ignored(String),
}

/// Reads a snapshot written for this exact config, if there is a usable one.
fn resume(config: &PpoConfig, path: &Path, trainer: &mut Trainer) -> Resume {
    let Ok(data) = std::fs::read(path) else {
        return Resume::Fresh;
    };
    let ignored =
        |why: &str| Resume::Ignored(format!("{}: {why}; training starts over", path.display()));
    let Ok(mut r) = Reader::new(&data, SNAPSHOT_MAGIC) else {
        return ignored("unreadable (damaged, or not a training snapshot of this version)");
    };
    match r.bytes() {
        Ok(d) if d == config_digest(config) => {}
        Ok(_) => return ignored("written for other training parameters"),
        Err(_) => return ignored("damaged"),
    }
    if trainer.load(&mut r).is_err() {
        return ignored("damaged");
    }
    match Columns::load(&mut r) {
        Ok(c) => Resume::Resumed(Box::new(c)),
        Err(_) => ignored("damaged"),
    }
}

/// One agent's training in progress: the trainer, its accumulated tables and its snapshots.
pub struct AgentRun {
    config: PpoConfig,
    trainer: Trainer,
    cols: Columns,
    snapshot: Option<std::path::PathBuf>,
    snapshot_every: std::time::Duration,
    last_snapshot: Instant,
    first: usize,
    start: Instant,
    ignored_snapshot: Option<String>,
    /// The memory [`PpoConfig::memory_bytes`] says this run needs, held until it is dropped.
    _memory: crate::memory::Reservation,
}

/// Reserves the memory `config` needs, or says which param to lower (before anything is
/// allocated: an allocation that fails aborts the process).
fn reserve_memory(config: &PpoConfig) -> Result<crate::memory::Reservation, ConfigError> {
    config.validate()?;
    let (needed, largest) = config.memory_bytes();
    crate::memory::reserve(needed).map_err(|e| ConfigError {
        field: largest,
        message: format!(
            "training {} (width {}: {} parameters, {} checkpoints kept; batch {}; {} env steps): \
             lower `{largest}`, or run where more memory is free",
            e,
            config.params.width,
            config.model_spec().layout().total,
            config.updates() / config.params.checkpoint_interval.max(1) + 1,
            config.batch(),
            config.params.total_steps
        ),
    })
}

impl AgentRun {
    /// Starts (or, with a usable snapshot in `work_dir`, resumes) one agent. With `work_dir` the
    /// whole state is snapshotted at checkpoint updates, at most every `snapshot_every`.
    pub fn new(
        config: &PpoConfig,
        work_dir: Option<&Path>,
        snapshot_every: std::time::Duration,
    ) -> Result<AgentRun, ConfigError> {
        let memory = reserve_memory(config)?;
        let mut trainer = Trainer::new(config.clone())?;
        let snapshot = work_dir.map(|d| d.join("snapshot.bin"));
        let mut ignored_snapshot = None;
        let cols = match &snapshot {
            Some(path) => match resume(config, path, &mut trainer) {
                Resume::Resumed(c) => *c,
                Resume::Fresh => Columns::default(),
                Resume::Ignored(why) => {
                    ignored_snapshot = Some(why);
                    trainer = Trainer::new(config.clone())?;
                    Columns::default()
                }
            },
            None => Columns::default(),
        };
        let first = trainer.updates_done();
        Ok(AgentRun {
            config: config.clone(),
            trainer,
            cols,
            snapshot,
            snapshot_every,
            last_snapshot: Instant::now(),
            first,
            start: Instant::now(),
            ignored_snapshot,
            _memory: memory,
        })
    }

    /// Why a snapshot found in the work folder could not be used, if one was.
    pub fn ignored_snapshot(&self) -> Option<&str> {
        self.ignored_snapshot.as_deref()
    }

    pub fn done(&self) -> bool {
        self.trainer.updates_done() >= self.config.updates()
    }

    pub fn env_steps(&self) -> u64 {
        self.trainer.env_steps()
    }

    /// The statistics of the last update.
    pub fn last_update(&self) -> Option<&UpdateStats> {
        self.cols.curve.last()
    }

    /// Finished episodes from the `from`-th on: `(env step at its end, length, return)`.
    pub fn episodes_from(&self, from: usize) -> impl Iterator<Item = (u64, u32, f64)> + '_ {
        let c = &self.cols;
        (from..c.ep_step.len()).map(|k| (c.ep_step[k], c.ep_len[k], c.ep_ret[k]))
    }

    /// Episodes finished so far.
    pub fn episode_count(&self) -> usize {
        self.cols.ep_step.len()
    }

    pub fn total_steps(&self) -> u64 {
        (self.config.updates() * self.config.batch()) as u64
    }

    /// One update with its bookkeeping; returns a short status note.
    pub fn step(&mut self) -> String {
        let j = self.trainer.updates_done();
        let updates = self.config.updates();
        let stats = self.trainer.train_update();
        let cols = &mut self.cols;
        for e in self.trainer.take_finished_episodes() {
            cols.ep_step.push(e.env_step);
            cols.ep_len.push(e.length);
            cols.ep_ret.push(e.ret);
            cols.ep_success.push(e.success);
        }
        let note = if stats.mean_episode_length.is_nan() {
            String::new()
        } else {
            format!("ep len {:.0}", stats.mean_episode_length)
        };
        cols.curve.push(stats);
        if self.trainer.checkpoint_due(j) {
            cols.checkpoint(&self.trainer, j);
            if let Some(path) = &self.snapshot {
                if self.last_snapshot.elapsed() >= self.snapshot_every && j + 1 < updates {
                    let mut w = Writer::new(SNAPSHOT_MAGIC);
                    w.bytes(&config_digest(&self.config));
                    self.trainer.save(&mut w);
                    cols.save(&mut w);
                    // A failed snapshot only costs the ability to resume; training goes on.
                    let _ = crate::fsutil::write_atomic(path, &w.finish());
                    self.last_snapshot = Instant::now();
                }
            }
        }
        note
    }

    /// The run's tables.
    pub fn finish(self) -> TrainRun {
        let (config, cols) = (&self.config, self.cols);
        let done_now = ((self.trainer.updates_done() - self.first) * config.batch()) as f64;
        let steps_per_s = done_now / self.start.elapsed().as_secs_f64().max(1e-9);
        let meta = provenance(config);
        let with_meta = |mut t: Table| {
            t.metadata = meta.clone();
            t
        };
        let c = &cols.curve;
        let f = |g: fn(&UpdateStats) -> f64| c.iter().map(g).collect();
        let curve = Curve {
            update: c.iter().map(|s| s.update as u64).collect(),
            env_steps: c.iter().map(|s| s.env_steps).collect(),
            episodes: c.iter().map(|s| s.episodes as u64).collect(),
            mean_episode_length: f(|s| s.mean_episode_length),
            success_rate: f(|s| s.success_rate),
            policy_loss: f(|s| s.policy_loss),
            value_loss: f(|s| s.value_loss),
            entropy: f(|s| s.entropy),
            aux_loss: f(|s| s.aux_loss),
            approx_kl: f(|s| s.approx_kl),
            clip_fraction: f(|s| s.clip_fraction),
            grad_norm: f(|s| s.grad_norm),
        }
        .into_table();
        let episodes = Episodes {
            env_step: cols.ep_step,
            length: cols.ep_len,
            ret: cols.ep_ret,
            success: cols.ep_success,
        }
        .into_table();
        let checkpoints = Checkpoints {
            update: cols.ck_update,
            env_steps: cols.ck_steps,
            param: cols.ck_param,
            shape: cols.ck_shape,
            values: cols.ck_values,
        }
        .into_table();
        let obs_rms = ObsRms {
            update: cols.rms_update,
            env_steps: cols.rms_steps,
            mean: cols.rms_mean,
            var: cols.rms_var,
            count: cols.rms_count,
        }
        .into_table();
        TrainRun {
            curve: with_meta(curve),
            episodes: with_meta(episodes),
            checkpoints: with_meta(checkpoints),
            obs_rms: with_meta(obs_rms),
            steps_per_s,
        }
    }
}

/// Like [`train`], but resumable through `work_dir` (see [`AgentRun::new`]): a killed and resumed run
/// gives the same tables as an uninterrupted one.
pub fn train_resumable(
    config: &PpoConfig,
    work_dir: Option<&Path>,
    snapshot_every: std::time::Duration,
    progress: &mut dyn Progress,
) -> Result<TrainRun, ConfigError> {
    train_watched(config, work_dir, snapshot_every, progress, &mut |_| {})
}

/// [`train_resumable`], calling `watch` after every update (live logs; it cannot change the run).
pub fn train_watched(
    config: &PpoConfig,
    work_dir: Option<&Path>,
    snapshot_every: std::time::Duration,
    progress: &mut dyn Progress,
    watch: &mut dyn FnMut(&AgentRun),
) -> Result<TrainRun, ConfigError> {
    let mut agent = AgentRun::new(config, work_dir, snapshot_every)?;
    if let Some(why) = agent.ignored_snapshot() {
        progress.warn(why);
    }
    while !agent.done() {
        let note = agent.step();
        progress.advance(agent.env_steps(), agent.total_steps(), &note);
        watch(&agent);
    }
    Ok(agent.finish())
}

/// Several agents trained in lockstep in one process, one update of each in turn: a single core
/// keeps many small agents going (e.g. one Slurm task per core for a whole seed range). Each agent's
/// tables are exactly those of training it alone. Progress counts the env steps of all agents.
pub fn train_lockstep(
    configs: &[PpoConfig],
    progress: &mut dyn Progress,
) -> Result<Vec<TrainRun>, ConfigError> {
    let mut agents = configs
        .iter()
        .map(|c| AgentRun::new(c, None, SNAPSHOT_EVERY))
        .collect::<Result<Vec<_>, _>>()?;
    let total: u64 = agents.iter().map(AgentRun::total_steps).sum();
    while agents.iter().any(|a| !a.done()) {
        for a in agents.iter_mut().filter(|a| !a.done()) {
            a.step();
        }
        let done: u64 = agents.iter().map(AgentRun::env_steps).sum();
        progress.advance(done, total, "");
    }
    Ok(agents.into_iter().map(AgentRun::finish).collect())
}

impl TrainRun {
    /// Writes the four tables as `<name>.parquet` into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> Result<(), TableError> {
        std::fs::create_dir_all(dir).map_err(|e| TableError::Io {
            path: dir.display().to_string(),
            message: format!("cannot create the output folder: {e}"),
        })?;
        for t in [
            &self.curve,
            &self.episodes,
            &self.checkpoints,
            &self.obs_rms,
        ] {
            t.write_parquet(&dir.join(format!("{}.parquet", t.name)))?;
        }
        Ok(())
    }
}

/// Mean length of the episodes that ended in the last `window` env steps of `episodes`
/// (the fidelity measure: mean episode length over the last 100k steps), read from its table
/// (the CLI's; see [`crate::analysis::curves::final_mean_length`]).
pub fn final_mean_length(episodes: &Table, window: u64) -> Result<f64, TableError> {
    Ok(crate::analysis::curves::final_mean_length(
        episodes.u64s("env_step")?,
        episodes.u32s("length")?,
        window,
    ))
}
