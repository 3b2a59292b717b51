//! The local executor: runs a pipeline's instances in dependency order on up to `jobs` threads
//! (each instance takes the threads it declares), skipping what the store already holds.
//!
//! A failed instance stops its dependents, not its siblings. Each instance runs under its key's lock
//! and re-checks the store after taking it, so concurrent runs compute every instance once.

use super::plan::{record, RunState};
use super::spec::Pipeline;
use super::stage::{check_outputs, InputInstance, StageContext};
use super::store::{Meta, Store, StoreError};
use crate::fsutil::now_unix;
use crate::progress::Progress;
use crate::table::{Column, Table};
use crate::yaml::Scalar;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Where a run keeps its data.
#[derive(Debug, Clone)]
pub struct Dirs {
    /// `data/store`.
    pub store: PathBuf,
    /// `data/runs`.
    pub runs: PathBuf,
    /// `reports`.
    pub reports: PathBuf,
}

impl Dirs {
    pub fn under(data: &Path, reports: &Path) -> Dirs {
        Dirs {
            store: data.join("store"),
            runs: data.join("runs"),
            reports: reports.to_path_buf(),
        }
    }

    /// `data/calibration.json`: the calibration cache beside the store (src/pipeline/calibrate.rs).
    pub fn calibration(&self) -> PathBuf {
        self.store.with_file_name("calibration.json")
    }
}

/// Command-line choices of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub jobs: usize,
    /// Run only these stages (and whatever they need that is not cached).
    pub only: Vec<String>,
    /// Recompute these stages' instances even if cached.
    pub force: Vec<String>,
    /// How often long instances save resumable state in their work folder (at the stage's own
    /// natural boundaries, so possibly less often).
    pub snapshot_every: std::time::Duration,
    /// Compute what the `only` stages need and the store lacks (`run`); false for `mwm-pipe report`,
    /// which draws from what exists and skips a report whose inputs are not computed.
    pub upstream: bool,
    /// TensorBoard event files of training instances go to `<dir>/<instance>/` (`run --tensorboard`).
    pub tensorboard: Option<PathBuf>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            jobs: 1,
            only: Vec::new(),
            force: Vec::new(),
            snapshot_every: std::time::Duration::from_secs(2),
            upstream: true,
            tensorboard: None,
        }
    }
}

/// How one instance ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Ran {
        seconds: f64,
    },
    Cached,
    /// `log`: where the message was written, or why it could not be (a read-only folder).
    Failed {
        message: String,
        log: Result<PathBuf, String>,
    },
    Skipped {
        because: String,
    },
}

/// `log: PATH`, or `log: not written (why)`, for a failed instance's line.
pub fn log_text(log: &Result<PathBuf, String>) -> String {
    match log {
        Ok(path) => format!("log: {}", path.display()),
        Err(why) => format!("log: not written ({why})"),
    }
}

/// Writes a failed instance's message to its log ([`log_path`]); the log, or why it could not be
/// written.
pub fn write_log(dirs: &Dirs, p: &Pipeline, id: &str, message: &str) -> Result<PathBuf, String> {
    let log = log_path(dirs, p, id);
    let written = match log.parent() {
        Some(d) => std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display())),
        None => Ok(()),
    };
    written
        .and_then(|()| {
            std::fs::write(&log, format!("{id}\n{message}\n"))
                .map_err(|e| format!("{}: {e}", log.display()))
        })
        .map(|()| log)
}

/// Receives lifecycle events (the CLI draws progress bars from them).
pub trait Observer: Sync {
    /// An instance starts computing; returns where its progress goes.
    fn started(&self, id: &str) -> Box<dyn Progress + Send>;
    fn finished(&self, id: &str, outcome: &Outcome);
    /// Something that did not stop the run but that the user should know (a damaged store entry
    /// moved aside).
    fn warning(&self, _id: &str, _message: &str) {}
    /// What an executor is doing that concerns no single instance's computation (jobs submitted,
    /// jobs of an earlier run adopted).
    fn note(&self, _message: &str) {}
    /// What the user should see even when progress is off (`--quiet`): that a run resumes an
    /// interrupted one.
    fn notice(&self, _message: &str) {}
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct Summary {
    /// `(instance index, outcome)` for every selected instance.
    pub outcomes: Vec<(usize, Outcome)>,
    pub seconds: f64,
    /// Why the run's own records (`state.json`, manifests, published files) could not be written
    /// (a full disk): the outcomes above still hold, and the store is as they say.
    pub bookkeeping: Option<String>,
}

impl Summary {
    pub fn count(&self, f: impl Fn(&Outcome) -> bool) -> usize {
        self.outcomes.iter().filter(|(_, o)| f(o)).count()
    }
}

/// A run that could not start or finish its bookkeeping.
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    #[error("--{flag} {stage}: no stage of that name in the pipeline (stages: {known})")]
    UnknownStage {
        flag: &'static str,
        stage: String,
        known: String,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("`{command}`: {message}")]
    Scheduler { command: String, message: String },
}

/// An instance id as a file name: `train[seed=0,aux=none]` → `train_seed=0,aux=none_`.
fn log_name(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_=.,".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Where a failed instance's message goes: `data/runs/<pipeline>/logs/<instance>.log`.
pub fn log_path(dirs: &Dirs, p: &Pipeline, id: &str) -> PathBuf {
    dirs.runs
        .join(&p.name)
        .join("logs")
        .join(format!("{}.log", log_name(id)))
}

fn input_instances(
    p: &Pipeline,
    store: &Store,
    i: usize,
) -> Result<Vec<InputInstance>, StoreError> {
    p.instances[i]
        .inputs
        .iter()
        .map(|&j| {
            let inst = &p.instances[j];
            let kind = p.stages[inst.stage].kind.kind();
            store.verify(kind, &inst.key)?;
            Ok(InputInstance {
                stage: p.stages[inst.stage].name.clone(),
                kind,
                id: inst.id.clone(),
                cell: inst.cell.clone(),
                params: inst.params.clone(),
                key: inst.key.clone(),
                dir: store.entry_dir(kind, &inst.key),
            })
        })
        .collect()
}

/// How an instance is computed: [`execute`]'s choices.
#[derive(Debug, Clone, Copy)]
pub struct InstanceOptions<'a> {
    /// Recompute it even if the store holds it.
    pub force: bool,
    pub snapshot_every: std::time::Duration,
    pub tensorboard: Option<&'a Path>,
}

/// What one [`attempt`] at an instance gave.
#[derive(Debug)]
pub enum Attempt {
    Done(Outcome),
    /// Another process holds its key's lock (named when its owner file says who): nothing was
    /// done; try again later.
    Held(Option<super::lock::Holder>),
}

/// The line that says an instance waits for a lock, and for whom.
pub fn waiting_message(p: &Pipeline, i: usize, holder: Option<&super::lock::Holder>) -> String {
    let inst = &p.instances[i];
    let by = holder.map_or_else(
        || "another process (its owner file is not written yet)".to_string(),
        |h| h.to_string(),
    );
    format!(
        "waiting: {} (key {}) is locked by {by}; it is computed once that process ends or \
         stores it",
        inst.id, inst.key
    )
}

/// Whether two holders are the same process in the same state (a wait is announced again only
/// when this changes).
fn same_holder(a: Option<&super::lock::Holder>, b: Option<&super::lock::Holder>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (&a.host, a.pid, a.stopped) == (&b.host, b.pid, b.stopped),
        (None, None) => true,
        _ => false,
    }
}

/// Computes instance `i` under its key's lock unless the store holds it (or `force`), waiting
/// for a lock another process holds and saying so (observer's notice, once per holder): what
/// `mwm-pipe exec` does inside a Slurm job. `run` uses [`attempt`] and computes other instances
/// while one waits.
pub fn execute(
    p: &Pipeline,
    dirs: &Dirs,
    i: usize,
    force: bool,
    snapshot_every: std::time::Duration,
    tensorboard: Option<&Path>,
    observer: &dyn Observer,
) -> Outcome {
    let opts = InstanceOptions {
        force,
        snapshot_every,
        tensorboard,
    };
    let mut waiting = super::lock::Waiting::default();
    let mut announced: Option<Option<super::lock::Holder>> = None;
    loop {
        match attempt(p, dirs, i, &opts, observer, &mut waiting) {
            Attempt::Done(o) => return o,
            Attempt::Held(holder) => {
                if !announced
                    .as_ref()
                    .is_some_and(|a| same_holder(a.as_ref(), holder.as_ref()))
                {
                    observer.notice(&waiting_message(p, i, holder.as_ref()));
                    announced = Some(holder);
                }
                std::thread::sleep(std::time::Duration::from_millis(500));
            }
        }
    }
}

/// One attempt at instance `i`: cached, computed under its key's lock, or [`Attempt::Held`]
/// at once when another process holds that lock. `waiting` carries what earlier attempts saw
/// of the lock (a silent owner of another host is broken after its timeout).
pub fn attempt(
    p: &Pipeline,
    dirs: &Dirs,
    i: usize,
    opts: &InstanceOptions,
    observer: &dyn Observer,
    waiting: &mut super::lock::Waiting,
) -> Attempt {
    let InstanceOptions {
        force,
        snapshot_every,
        tensorboard,
    } = *opts;
    let store = Store::new(&dirs.store);
    let inst = &p.instances[i];
    let decl = &p.stages[inst.stage];
    let kind = decl.kind;
    let fail = |message: String| {
        Attempt::Done(Outcome::Failed {
            log: write_log(dirs, p, &inst.id, &message),
            message,
        })
    };
    // A complete entry is used without its lock (it exists whole or not at all), so a complete
    // store on a read-only mount runs to "all cached"; what is not complete is locked and
    // re-checked, as another process may be computing it.
    if !force
        && store.exists(kind.kind(), &inst.key)
        && store.verify(kind.kind(), &inst.key).is_ok()
    {
        return Attempt::Done(Outcome::Cached);
    }
    let _lock = match store.try_lock(kind.kind(), &inst.key, waiting) {
        Ok(super::lock::Attempt::Taken(l)) => l,
        Ok(super::lock::Attempt::Held(holder)) => return Attempt::Held(holder),
        Err(e) => return fail(e.to_string()),
    };
    if store.exists(kind.kind(), &inst.key) {
        match store.verify(kind.kind(), &inst.key) {
            Ok(_) if !force => return Attempt::Done(Outcome::Cached),
            Ok(_) => {}
            Err(damage) => match store.retire(kind.kind(), &inst.key) {
                Ok(moved) => observer.warning(
                    &inst.id,
                    &format!(
                        "{damage}; moved to {} and computed again by this run",
                        moved.map_or_else(
                            || "nowhere (it vanished)".into(),
                            |p| p.display().to_string()
                        )
                    ),
                ),
                Err(e) => return fail(e.to_string()),
            },
        }
    }
    let inputs = match input_instances(p, &store, i) {
        Ok(v) => v,
        Err(e) => {
            return fail(format!(
                "an input is not usable: {e}; the next run moves it aside and computes it again"
            ))
        }
    };
    let work_dir = store.work_dir(kind.kind(), &inst.key);
    if let Err(e) = std::fs::create_dir_all(&work_dir) {
        return fail(format!("{}: {e}", work_dir.display()));
    }
    let started = now_unix();
    let mut progress = observer.started(&inst.id);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut ctx = StageContext {
            pipeline: &p.name,
            pipeline_file: &p.file,
            instance: &inst.id,
            params: &inst.params,
            inputs: &inputs,
            work_dir: work_dir.clone(),
            cache_dir: store.cache_dir(kind.kind()),
            snapshot_every,
            tensorboard: tensorboard.map(|d| d.join(log_name(&inst.id))),
            threads: decl.threads,
            progress: progress.as_mut(),
        };
        kind.run(&mut ctx)
    }));
    let output = match result {
        Ok(Ok(o)) => o,
        Ok(Err(e)) => return fail(e.chain()),
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            return fail(format!(
                "the stage panicked (a bug in mwm-pipe: please file an issue with this message): {what}"
            ));
        }
    };
    if let Err(bug) = check_outputs(kind.kind(), &kind.outputs(), &output) {
        return fail(bug);
    }
    let meta = Meta {
        pipeline: p.name.clone(),
        instance: inst.id.clone(),
        params: inst.params.clone(),
        inputs: super::plan::input_pairs(p, i),
        seed: kind.seed(&inst.params),
        ..Meta::new(&inst.key, kind.kind(), kind.version(), started)
    };
    if let Err(e) = store.commit(meta, &output) {
        return fail(e.to_string());
    }
    let _ = std::fs::remove_dir_all(&work_dir);
    for note in &output.notes {
        observer.note(&format!("{}: {note}", inst.id));
    }
    Attempt::Done(Outcome::Ran {
        seconds: now_unix() - started,
    })
}

/// The instances a run touches: everything, or the `only` stages plus their transitive inputs.
pub(crate) fn selection(p: &Pipeline, only: &[usize]) -> Vec<bool> {
    let mut wanted = vec![only.is_empty(); p.instances.len()];
    if only.is_empty() {
        return wanted;
    }
    for i in (0..p.instances.len()).rev() {
        if only.contains(&p.instances[i].stage) {
            wanted[i] = true;
        }
        if wanted[i] {
            for &j in &p.instances[i].inputs {
                wanted[j] = true;
            }
        }
    }
    wanted
}

pub(crate) fn stage_indices(
    p: &Pipeline,
    names: &[String],
    flag: &'static str,
) -> Result<Vec<usize>, ExecError> {
    names
        .iter()
        .map(|n| {
            p.stages
                .iter()
                .position(|s| s.name == *n)
                .ok_or_else(|| ExecError::UnknownStage {
                    flag,
                    stage: n.clone(),
                    known: p
                        .stages
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
        })
        .collect()
}

/// Prepares a run: removes the temporaries dead processes of this host left in the store and in
/// `data/runs/<pipeline>/`, says so when an earlier run of this pipeline on this host ended without
/// finishing (a signal, a SIGKILL: its marker is still there) — this run then resumes it — and
/// marks this run as in progress with `data/runs/<pipeline>/.running-<host>-<pid>`, which it
/// removes when it ends. Returns the marker; none where the folder is read-only (such a run can
/// only find its instances cached).
fn mark_running(
    p: &Pipeline,
    dirs: &Dirs,
    wanted: &[bool],
    observer: &dyn Observer,
) -> Option<PathBuf> {
    let store = Store::new(&dirs.store);
    let run_dir = dirs.runs.join(&p.name);
    let mut swept = store.sweep();
    swept.extend(super::store::sweep_dir(&run_dir));
    if let Some(first) = swept.first() {
        observer.notice(&format!(
            "removed {} temporaries that processes which no longer run left behind (e.g. {})",
            swept.len(),
            first.display()
        ));
    }
    let prefix = format!(".running-{}-", crate::fsutil::hostname());
    let mut interrupted = 0;
    for e in std::fs::read_dir(&run_dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let pid = name.strip_prefix(&prefix).and_then(|p| p.parse().ok());
        if pid.is_some_and(|pid| !crate::fsutil::pid_alive(pid)) {
            interrupted += 1;
            let _ = std::fs::remove_file(e.path());
        }
    }
    if interrupted > 0 {
        let mine: Vec<usize> = (0..p.instances.len()).filter(|&i| wanted[i]).collect();
        let kind = |i: usize| p.stages[p.instances[i].stage].kind.kind();
        let stored = mine
            .iter()
            .filter(|&&i| store.exists(kind(i), &p.instances[i].key))
            .count();
        let partial = mine
            .iter()
            .filter(|&&i| {
                !store.exists(kind(i), &p.instances[i].key)
                    && store.work_dir(kind(i), &p.instances[i].key).is_dir()
            })
            .count();
        let from_work = if partial > 0 {
            format!(", {partial} continue from the work they saved")
        } else {
            String::new()
        };
        observer.notice(&format!(
            "resuming: an earlier run of {} was interrupted; {stored} of {} instances already \
             stored{from_work}",
            p.name,
            mine.len()
        ));
    }
    std::fs::create_dir_all(&run_dir).ok()?;
    let marker = run_dir.join(format!("{prefix}{}", std::process::id()));
    std::fs::write(&marker, format!("{}\n", now_unix())).ok()?;
    Some(marker)
}

/// Runs the pipeline; afterwards writes `state.json`, the per-stage manifests and published files.
pub fn run(
    p: &Pipeline,
    dirs: &Dirs,
    opts: &RunOptions,
    observer: &dyn Observer,
) -> Result<Summary, ExecError> {
    let start = std::time::Instant::now();
    let only = stage_indices(p, &opts.only, "only")?;
    let force = stage_indices(p, &opts.force, "force")?;
    let wanted = selection(p, &only);
    let jobs = opts.jobs.max(1);
    let n = p.instances.len();
    let mut outcome: Vec<Option<Outcome>> = vec![None; n];
    let mut running = vec![false; n];
    if !opts.upstream {
        let store = Store::new(&dirs.store);
        for (i, inst) in p.instances.iter().enumerate() {
            if wanted[i] && !only.contains(&inst.stage) {
                let kind = p.stages[inst.stage].kind.kind();
                outcome[i] = Some(if store.exists(kind, &inst.key) {
                    Outcome::Cached
                } else {
                    Outcome::Skipped {
                        because: "not computed (`mwm-pipe run` computes it)".into(),
                    }
                });
            }
        }
    }
    let marker = mark_running(p, dirs, &wanted, observer);
    let mut budget = jobs;
    // Keys being computed: an instance whose key another instance of this run is computing (two
    // studies' stages naming one agent) waits for it and then finds it stored, instead of holding a
    // worker while it waits on the lock.
    let mut busy: std::collections::HashSet<(&str, &str)> = std::collections::HashSet::new();
    let key_of = |i: usize| {
        (
            p.stages[p.instances[i].stage].kind.kind(),
            p.instances[i].key.as_str(),
        )
    };
    // An instance whose lock another process holds waits without a worker: it is tried again
    // after `RETRY`, and what does not need it runs meanwhile. Per instance: when to try again,
    // what its attempts saw of the lock, and the holder last announced.
    const RETRY: std::time::Duration = std::time::Duration::from_secs(1);
    let mut retry_at: Vec<Option<std::time::Instant>> = vec![None; n];
    let mut waiting: Vec<Option<super::lock::Waiting>> = (0..n).map(|_| None).collect();
    let mut announced: Vec<Option<Option<super::lock::Holder>>> = vec![None; n];
    std::thread::scope(|scope| {
        type Report = (usize, Attempt, super::lock::Waiting);
        let (tx, rx) = mpsc::channel::<Report>();
        let mut in_flight = 0usize;
        loop {
            let now = std::time::Instant::now();
            for i in 0..n {
                if !wanted[i] || running[i] || outcome[i].is_some() {
                    continue;
                }
                if retry_at[i].is_some_and(|t| t > now) {
                    continue;
                }
                let inputs = &p.instances[i].inputs;
                if let Some(&bad) = inputs.iter().find(|&&j| {
                    matches!(
                        outcome[j],
                        Some(Outcome::Failed { .. } | Outcome::Skipped { .. })
                    )
                }) {
                    let o = Outcome::Skipped {
                        because: format!("input {} did not complete", p.instances[bad].id),
                    };
                    observer.finished(&p.instances[i].id, &o);
                    outcome[i] = Some(o);
                    continue;
                }
                if !inputs
                    .iter()
                    .all(|&j| matches!(outcome[j], Some(Outcome::Ran { .. } | Outcome::Cached)))
                {
                    continue;
                }
                let threads = p.stages[p.instances[i].stage].threads.min(jobs);
                if threads > budget || busy.contains(&key_of(i)) {
                    continue;
                }
                budget -= threads;
                busy.insert(key_of(i));
                running[i] = true;
                in_flight += 1;
                let tx = tx.clone();
                let instance_opts = InstanceOptions {
                    force: force.contains(&p.instances[i].stage),
                    snapshot_every: opts.snapshot_every,
                    tensorboard: opts.tensorboard.as_deref(),
                };
                let mut seen = waiting[i].take().unwrap_or_default();
                scope.spawn(move || {
                    // Whatever happens inside, the scheduler hears back (no hang on a bug).
                    let a = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| attempt(p, dirs, i, &instance_opts, observer, &mut seen)))
                        .unwrap_or_else(|_| {
                            let message = "mwm-pipe panicked while storing this instance (a bug: please file an issue with this message)";
                            Attempt::Done(Outcome::Failed {
                                message: message.into(),
                                log: write_log(dirs, p, &p.instances[i].id, message),
                            })
                        });
                    let _ = tx.send((i, a, seen));
                });
            }
            let next_retry = (0..n)
                .filter(|&i| outcome[i].is_none() && !running[i])
                .filter_map(|i| retry_at[i])
                .min();
            if in_flight == 0 && next_retry.is_none() {
                break;
            }
            let report = match next_retry {
                Some(t) => {
                    match rx.recv_timeout(t.saturating_duration_since(std::time::Instant::now())) {
                        Ok(r) => r,
                        Err(mpsc::RecvTimeoutError::Timeout) => continue,
                        Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    }
                }
                None => match rx.recv() {
                    Ok(r) => r,
                    Err(_) => break,
                },
            };
            let (i, a, seen) = report;
            in_flight -= 1;
            running[i] = false;
            busy.remove(&key_of(i));
            budget += p.stages[p.instances[i].stage].threads.min(jobs);
            match a {
                Attempt::Done(o) => {
                    retry_at[i] = None;
                    observer.finished(&p.instances[i].id, &o);
                    outcome[i] = Some(o);
                }
                Attempt::Held(holder) => {
                    if !announced[i]
                        .as_ref()
                        .is_some_and(|h| same_holder(h.as_ref(), holder.as_ref()))
                    {
                        observer.notice(&format!(
                            "{}; running what does not need it meanwhile",
                            waiting_message(p, i, holder.as_ref())
                        ));
                        announced[i] = Some(holder);
                    }
                    waiting[i] = Some(seen);
                    retry_at[i] = Some(std::time::Instant::now() + RETRY);
                }
            }
        }
    });
    let outcomes: Vec<(usize, Outcome)> = outcome
        .into_iter()
        .enumerate()
        .filter(|(i, _)| opts.upstream || only.contains(&p.instances[*i].stage))
        .filter_map(|(i, o)| o.map(|o| (i, o)))
        .collect();
    let mut bookkeeping = finish(p, dirs, observer).err().map(|e| e.to_string());
    let run_dir = dirs.runs.join(&p.name);
    if bookkeeping.is_some()
        && outcomes.iter().all(|(_, o)| *o == Outcome::Cached)
        && !writable(&run_dir)
    {
        // Nothing was computed and the records cannot be written here: a complete store on a
        // read-only folder, which is fine to read results from.
        observer.notice(&format!(
            "{} is read-only: its manifests were not updated (nothing was computed)",
            run_dir.display()
        ));
        bookkeeping = None;
    }
    if let Some(m) = marker {
        let _ = std::fs::remove_file(m);
    }
    Ok(Summary {
        outcomes,
        seconds: start.elapsed().as_secs_f64(),
        bookkeeping,
    })
}

/// A matrix axis as a manifest column of its YAML type: integers, numbers, booleans, else text.
fn axis_column(values: Vec<Scalar>) -> Column {
    if values.iter().all(|v| matches!(v, Scalar::Int(_))) {
        Column::I64(
            values
                .iter()
                .map(|v| if let Scalar::Int(i) = v { *i } else { 0 })
                .collect(),
        )
    } else if values
        .iter()
        .all(|v| matches!(v, Scalar::Int(_) | Scalar::Float(_)))
    {
        Column::F64(
            values
                .iter()
                .map(|v| match v {
                    Scalar::Int(i) => *i as f64,
                    Scalar::Float(f) => *f,
                    _ => f64::NAN,
                })
                .collect(),
        )
    } else if values.iter().all(|v| matches!(v, Scalar::Bool(_))) {
        Column::Bool(
            values
                .iter()
                .map(|v| matches!(v, Scalar::Bool(true)))
                .collect(),
        )
    } else {
        Column::Str(values.iter().map(Scalar::text).collect())
    }
}

/// Bookkeeping after a run: `state.json`, `data/runs/<pipeline>/<stage>.parquet` manifests and
/// `reports/<pipeline>/<stage>/` copies of published files.
///
/// Nothing is written that already holds what it would hold, so a run that changed nothing
/// writes nothing (a complete store on a read-only folder). An unreadable `state.json` is not
/// silently replaced: it is kept as `state.json.unreadable` and the observer is warned.
pub fn finish(p: &Pipeline, dirs: &Dirs, observer: &dyn Observer) -> Result<(), ExecError> {
    let store = Store::new(&dirs.store);
    let io = |path: &Path, e: &dyn std::fmt::Display| ExecError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let mut state = match RunState::read(&dirs.runs, &p.name) {
        Ok(s) => s,
        Err(why) => {
            let aside = super::plan::RunState::unreadable_path(&dirs.runs, &p.name);
            let from = RunState::path(&dirs.runs, &p.name);
            std::fs::rename(&from, &aside).map_err(|e| io(&from, &e))?;
            observer.warning(
                &p.name,
                &format!(
                    "{why}; the reasons `plan` gave for stale instances are lost (they show as \
                     missing); kept as {} and replaced by a state rebuilt from the store",
                    aside.display()
                ),
            );
            RunState::default()
        }
    };
    let run_dir = dirs.runs.join(&p.name);
    std::fs::create_dir_all(&run_dir).map_err(|e| io(&run_dir, &e))?;
    // `(instance, folder under reports/<pipeline>/)` of every published page, and
    // `(instance, file under reports/<pipeline>/)` of every published file that is not in one.
    let mut published: Vec<(String, String)> = Vec::new();
    let mut loose: Vec<(String, String)> = Vec::new();
    for (si, s) in p.stages.iter().enumerate() {
        let kind = s.kind.kind();
        let mut ids = Vec::new();
        let mut keys = Vec::new();
        let mut dirs_col = Vec::new();
        let mut axes: Vec<(String, Vec<Scalar>)> = s
            .foreach
            .iter()
            .map(|&a| (p.axes[a].name.clone(), vec![]))
            .collect();
        let mut tables: Vec<(String, Vec<String>)> = Vec::new();
        for (i, inst) in p
            .instances
            .iter()
            .enumerate()
            .filter(|(_, x)| x.stage == si)
        {
            if !store.exists(kind, &inst.key) {
                continue;
            }
            state.instances.insert(inst.id.clone(), record(p, i));
            let dir = store.entry_dir(kind, &inst.key);
            let meta: Meta = std::fs::read_to_string(dir.join("meta.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .ok_or_else(|| io(&dir, &"meta.json is unreadable"))?;
            let row = ids.len();
            ids.push(inst.id.clone());
            keys.push(inst.key.clone());
            dirs_col.push(dir.display().to_string());
            for (((_, col), &a), (_, v)) in axes.iter_mut().zip(&s.foreach).zip(&inst.cell) {
                let value = p.axes[a].values.iter().find(|x| x.text() == *v);
                col.push(value.cloned().unwrap_or_else(|| Scalar::Str(v.clone())));
            }
            for t in &meta.tables {
                let name = format!("{}_path", t.name.trim_end_matches(".parquet"));
                let idx = match tables.iter().position(|(n, _)| *n == name) {
                    Some(k) => k,
                    None => {
                        tables.push((name, vec![String::new(); row]));
                        tables.len() - 1
                    }
                };
                tables[idx].1.push(dir.join(&t.name).display().to_string());
            }
            for (_, col) in tables.iter_mut() {
                col.resize(row + 1, String::new());
            }
            if s.kind.publishes() {
                // One folder per instance when a publishing stage expands over axes.
                let mut dest = dirs.reports.join(&p.name).join(&s.name);
                if !inst.cell.is_empty() {
                    let cell: Vec<String> =
                        inst.cell.iter().map(|(a, v)| format!("{a}={v}")).collect();
                    dest = dest.join(cell.join(","));
                }
                std::fs::create_dir_all(&dest).map_err(|e| io(&dest, &e))?;
                // Files an earlier version published and this one does not are removed (folders
                // of per-cell instances stay).
                for old in std::fs::read_dir(&dest)
                    .map_err(|e| io(&dest, &e))?
                    .flatten()
                {
                    let name = old.file_name().to_string_lossy().into_owned();
                    if old.path().is_file() && !meta.files.iter().any(|f| f.name == name) {
                        std::fs::remove_file(old.path()).map_err(|e| io(&old.path(), &e))?;
                    }
                }
                for f in &meta.files {
                    let (from, to) = (dir.join(&f.name), dest.join(&f.name));
                    if !same_bytes(&from, &to) {
                        std::fs::copy(&from, &to).map_err(|e| io(&to, &e))?;
                    }
                }
                let rel = dest
                    .strip_prefix(dirs.reports.join(&p.name))
                    .unwrap_or(&dest)
                    .to_string_lossy()
                    .into_owned();
                if dest.join("index.html").is_file() {
                    published.push((inst.id.clone(), rel));
                } else {
                    loose.extend(
                        meta.files
                            .iter()
                            .map(|f| (inst.id.clone(), format!("{rel}/{}", f.name))),
                    );
                }
            }
        }
        let mut t = Table::new(&s.name)
            .with("instance", Column::Str(ids))
            .with("key", Column::Str(keys))
            .with_meta("pipeline", p.name.clone())
            .with_meta("kind", kind);
        for (a, v) in axes {
            t.columns.push((a, axis_column(v)));
        }
        t.columns.push(("dir".into(), Column::Str(dirs_col)));
        for (name, v) in tables {
            t.columns.push((name, Column::Str(v)));
        }
        let path = run_dir.join(format!("{}.parquet", s.name));
        if Table::read_parquet(&path).ok().as_ref() != Some(&t) {
            t.write_parquet(&path).map_err(|e| match e {
                // Its message names the path already.
                crate::table::TableError::Io { path, message } => ExecError::Io { path, message },
                e => io(&path, &e),
            })?;
        }
    }
    if !published.is_empty() {
        let top = dirs.reports.join(&p.name).join("index.html");
        let page = top_page(p, &dirs.reports.join(&p.name), &published, &loose)
            .map_err(|e| io(&top, &e))?;
        if std::fs::read(&top).ok().as_deref() != Some(page.as_bytes()) {
            crate::fsutil::write_atomic(&top, page.as_bytes()).map_err(|e| io(&top, &e))?;
        }
    }
    state
        .save(&dirs.runs, &p.name)
        .map_err(|e| io(&run_dir, &e))
}

/// Whether this process may write into `dir` (false on a read-only mount or without permission).
fn writable(dir: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: access(2) reads the NUL-terminated path this function owns.
    unsafe { libc::access(c.as_ptr(), libc::W_OK) == 0 }
}

/// Whether two files hold the same bytes (false if either is unreadable).
fn same_bytes(a: &Path, b: &Path) -> bool {
    match (std::fs::read(a), std::fs::read(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// `reports/<pipeline>/index.html`: the one published page itself (its figures are embedded; a
/// `<base>` points its file links into the stage folder), or, when several stages publish pages,
/// one page holding all of them in pipeline order (see [`rebase`]) under a table of contents that
/// also links every published file outside a page (e.g. `findings/findings.md`).
fn top_page(
    p: &Pipeline,
    root: &Path,
    published: &[(String, String)],
    loose: &[(String, String)],
) -> std::io::Result<String> {
    if let ([(_, rel)], []) = (published, loose) {
        let page = std::fs::read_to_string(root.join(rel).join("index.html"))?;
        let base = format!("<head>\n<base href=\"{rel}/\">");
        return Ok(page.replacen("<head>", &base, 1));
    }
    let mut style = String::new();
    let mut parts = Vec::new();
    for (id, rel) in published {
        let page = std::fs::read_to_string(root.join(rel).join("index.html"))?;
        if style.is_empty() {
            style = between(&page, "<style>", "</style>")
                .unwrap_or_default()
                .to_string();
        }
        let title = between(&page, "<title>", "</title>")
            .unwrap_or(id)
            .to_string();
        let anchor: String = rel
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect();
        let body = between(&page, "<body>", "</body>").unwrap_or(&page);
        parts.push((title, anchor.clone(), rebase(body, rel, &anchor)));
    }
    let anchors: Vec<(String, String)> = published
        .iter()
        .zip(&parts)
        .map(|((_, rel), (_, anchor, _))| (rel.clone(), anchor.clone()))
        .collect();
    for ((_, rel), part) in published.iter().zip(parts.iter_mut()) {
        part.2 = link_within(&part.2, rel, &anchors);
    }
    let mut h = format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{0}</title>\n<style>{style}</style>\n</head>\n<body>\n<h1>Pipeline {0}</h1>\n<nav id=\"contents\">\n<ul>\n",
        p.name
    );
    for (title, anchor, _) in &parts {
        h.push_str(&format!("<li><a href=\"#{anchor}\">{title}</a></li>\n"));
    }
    for (id, file) in loose {
        h.push_str(&format!("<li><a href=\"{file}\">{file}</a> ({id})</li>\n"));
    }
    h.push_str("</ul>\n</nav>\n");
    for (_, anchor, body) in &parts {
        h.push_str(&format!("<section id=\"{anchor}\">\n{body}\n</section>\n"));
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// Links of the page published at `rel` into another page of the combined page
/// (`../report/index.html#fig08`, rebased to `rel/../report/index.html#fig08`) made into links to
/// that page's section here (`#report-fig08`); `anchors` pairs each published folder with its prefix.
fn link_within(body: &str, rel: &str, anchors: &[(String, String)]) -> String {
    let mut out = body.to_string();
    for (other, anchor) in anchors {
        out = out.replace(
            &format!("href=\"{rel}/../{other}/index.html#"),
            &format!("href=\"#{anchor}-"),
        );
    }
    out
}

/// The text between the first `open` and the next `close`.
fn between<'a>(page: &'a str, open: &str, close: &str) -> Option<&'a str> {
    let start = page.find(open)? + open.len();
    let len = page[start..].find(close)?;
    Some(&page[start..start + len])
}

/// One published page's body made to live inside the combined page at `reports/<pipeline>/`:
/// its element ids and in-page anchors get the prefix `anchor-` (two reports both have a `fig05`),
/// and its relative links and sources point into its folder `rel`. Absolute and `data:` URLs stay.
fn rebase(body: &str, rel: &str, anchor: &str) -> String {
    let mut out = String::with_capacity(body.len() + 1024);
    let mut rest = body;
    while let Some((at, attr)) = [" id=\"", " href=\"", " src=\""]
        .iter()
        .filter_map(|a| rest.find(a).map(|k| (k, *a)))
        .min()
    {
        let value_at = at + attr.len();
        out.push_str(&rest[..value_at]);
        rest = &rest[value_at..];
        if attr == " id=\"" {
            out.push_str(anchor);
            out.push('-');
        } else if let Some(fragment) = rest.strip_prefix('#') {
            out.push('#');
            out.push_str(anchor);
            out.push('-');
            rest = fragment;
        } else {
            let end = rest.find('"').unwrap_or(rest.len());
            let url = &rest[..end];
            if !(url.contains(':') || url.starts_with('/')) {
                out.push_str(rel);
                out.push('/');
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_between_published_pages_become_links_within_the_combined_page() {
        let body = rebase(
            r#"<a href="../report/batch=1600/index.html#fig08">FW</a> <a href="findings.md">md</a>"#,
            "findings",
            "findings",
        );
        let anchors = [(
            "report/batch=1600".to_string(),
            "report-batch-1600".to_string(),
        )];
        assert_eq!(
            link_within(&body, "findings", &anchors),
            r##"<a href="#report-batch-1600-fig08">FW</a> <a href="findings/findings.md">md</a>"##
        );
    }

    #[test]
    fn a_page_rebased_into_the_combined_page_keeps_its_links_and_ids_unique() {
        let body = r##"<nav><a href="#fig05">fig05</a></nav>
<section id="fig05"><img src="data:image/png;base64,AAAA" alt="x">
<a href="fig05.png">fig05.png</a> <a href="https://example.org/a">out</a> <a href="/abs">abs</a></section>"##;
        let got = rebase(body, "report/batch=1600", "report-batch-1600");
        assert_eq!(
            got,
            r##"<nav><a href="#report-batch-1600-fig05">fig05</a></nav>
<section id="report-batch-1600-fig05"><img src="data:image/png;base64,AAAA" alt="x">
<a href="report/batch=1600/fig05.png">fig05.png</a> <a href="https://example.org/a">out</a> <a href="/abs">abs</a></section>"##
        );
        assert_eq!(between("<a><b>x</b></a>", "<b>", "</b>"), Some("x"));
        assert_eq!(between("<a>", "<b>", "</b>"), None);
    }
}
