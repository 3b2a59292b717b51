//! A whole training run as tables: the learning curve, every finished episode, checkpoints (weights
//! and observation statistics) — what `mwm-pipe train` writes and the `train` stage caches.

use super::ppo::{ConfigError, PpoConfig, Trainer, UpdateStats};
use crate::progress::Progress;
use crate::table::{Column, Table, TableError};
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
        ("seed".to_string(), config.seed.to_string()),
    ];
    m.extend(
        config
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

impl Columns {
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
    let mut trainer = Trainer::new(config.clone())?;
    let updates = config.updates();
    let total = (updates * config.batch()) as u64;
    let mut cols = Columns::default();
    let start = Instant::now();
    for j in 0..updates {
        let stats = trainer.train_update();
        for e in trainer.take_finished_episodes() {
            cols.ep_step.push(e.env_step);
            cols.ep_len.push(e.length);
            cols.ep_ret.push(e.ret);
            cols.ep_success.push(e.success);
        }
        if trainer.checkpoint_due(j) {
            cols.checkpoint(&trainer, j);
        }
        let note = if stats.mean_episode_length.is_nan() {
            String::new()
        } else {
            format!("ep len {:.0}", stats.mean_episode_length)
        };
        cols.curve.push(stats);
        progress.advance(trainer.env_steps(), total, &note);
    }
    let steps_per_s = total as f64 / start.elapsed().as_secs_f64();
    let meta = provenance(config);
    let with_meta = |mut t: Table| {
        t.metadata = meta.clone();
        t
    };
    let c = &cols.curve;
    let f = |g: fn(&UpdateStats) -> f64| Column::F64(c.iter().map(g).collect());
    let curve = Table::new("curve")
        .with(
            "update",
            Column::U64(c.iter().map(|s| s.update as u64).collect()),
        )
        .with(
            "env_steps",
            Column::U64(c.iter().map(|s| s.env_steps).collect()),
        )
        .with(
            "episodes",
            Column::U64(c.iter().map(|s| s.episodes as u64).collect()),
        )
        .with("mean_episode_length", f(|s| s.mean_episode_length))
        .with("success_rate", f(|s| s.success_rate))
        .with("policy_loss", f(|s| s.policy_loss))
        .with("value_loss", f(|s| s.value_loss))
        .with("entropy", f(|s| s.entropy))
        .with("aux_loss", f(|s| s.aux_loss))
        .with("approx_kl", f(|s| s.approx_kl))
        .with("clip_fraction", f(|s| s.clip_fraction))
        .with("grad_norm", f(|s| s.grad_norm));
    let episodes = Table::new("episodes")
        .with("env_step", Column::U64(cols.ep_step))
        .with("length", Column::U32(cols.ep_len))
        .with("return", Column::F64(cols.ep_ret))
        .with("success", Column::Bool(cols.ep_success));
    let checkpoints = Table::new("checkpoints")
        .with("update", Column::U64(cols.ck_update))
        .with("env_steps", Column::U64(cols.ck_steps))
        .with("param", Column::Str(cols.ck_param))
        .with("shape", Column::ListU64(cols.ck_shape))
        .with("values", Column::ListF32(cols.ck_values));
    let obs_rms = Table::new("obs_rms")
        .with("update", Column::U64(cols.rms_update))
        .with("env_steps", Column::U64(cols.rms_steps))
        .with("mean", Column::ListF64(cols.rms_mean))
        .with("var", Column::ListF64(cols.rms_var))
        .with("count", Column::F64(cols.rms_count));
    Ok(TrainRun {
        curve: with_meta(curve),
        episodes: with_meta(episodes),
        checkpoints: with_meta(checkpoints),
        obs_rms: with_meta(obs_rms),
        steps_per_s,
    })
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
/// (the fidelity measure: mean episode length over the last 100k steps).
pub fn final_mean_length(episodes: &Table, window: u64) -> Result<f64, TableError> {
    let steps = episodes.u64s("env_step")?;
    let lengths = episodes.u32s("length")?;
    let last = steps.iter().copied().max().unwrap_or(0);
    let (sum, n) = steps
        .iter()
        .zip(lengths)
        .filter(|(s, _)| **s + window > last)
        .fold((0.0, 0usize), |(s, n), (_, l)| (s + f64::from(*l), n + 1));
    Ok(if n == 0 { f64::NAN } else { sum / n as f64 })
}
