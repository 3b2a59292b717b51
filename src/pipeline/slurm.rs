//! The Slurm executor: the same store as a local run, computed by Slurm jobs.
//!
//! The store is on a filesystem every node sees. Each instance is computed by `mwm-pipe exec FILE
//! --tasks LIST --task N` inside an array task, under the same per-key lock as the local executor
//! ([`super::lock`], safe on shared filesystems). `run` submits a stage's instances once their
//! inputs are stored, as job arrays (one `sbatch --array=0-N%limit` per stage and wave, at most
//! [`SlurmSettings::array_size`] tasks each, several instances per task with `pack`), keeps at most
//! [`SlurmSettings::max_jobs`] of its tasks in the queue, and follows them with one `squeue` call
//! per poll (`sacct` needs slurmdbd, which small clusters often lack).
//!
//! Submitting when inputs are done (instead of `--dependency=afterok`) keeps the queue bounded and
//! leaves no jobs waiting forever on a failed dependency; it costs one poll interval per stage.
//!
//! Every submission is first recorded in `data/runs/<pipeline>/slurm/ledger.json` with the job
//! name and task index, then submitted. An interrupted `run` leaves its jobs queued; the next one
//! finds them in the queue by name and task and waits for them instead of submitting again.

use super::exec::{self, log_path, Dirs, ExecError, Observer, Outcome, Summary};
use super::resources::{SlurmResources, SlurmSettings};
use super::spec::Pipeline;
use super::store::{Meta, Store};
use crate::fsutil::now_unix;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

/// How jobs call mwm-pipe back.
#[derive(Debug, Clone)]
pub struct JobCommand {
    /// The mwm-pipe binary the jobs run (on the shared filesystem).
    pub binary: PathBuf,
    /// The pipeline file, absolute.
    pub file: PathBuf,
    /// The data folder (`--data`), absolute.
    pub data: PathBuf,
    /// `--set` overrides as given to `run` (the jobs must expand the same pipeline).
    pub overrides: Vec<String>,
    /// The jobs' working folder (`--chdir`).
    pub cwd: PathBuf,
}

/// One submitted instance, as remembered across runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submitted {
    pub instance: String,
    /// The array's job name (`mwm-<pipeline>-<stage>-<token>`), unique per submission.
    pub name: String,
    pub task: usize,
    /// The array's job id, once sbatch has answered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub job: Option<String>,
    /// The task's Slurm log.
    pub log: PathBuf,
    pub submitted_unix: f64,
}

/// `data/runs/<pipeline>/slurm/ledger.json`: key → its latest submission.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Ledger {
    pub submitted: BTreeMap<String, Submitted>,
}

impl Ledger {
    pub fn path(dirs: &Dirs, p: &Pipeline) -> PathBuf {
        slurm_dir(dirs, p).join("ledger.json")
    }

    /// The ledger, empty if there is none (an unreadable one only loses adoption: the per-key lock
    /// still keeps a duplicate job from computing an instance twice).
    pub fn load(dirs: &Dirs, p: &Pipeline) -> Ledger {
        std::fs::read_to_string(Self::path(dirs, p))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default()
    }

    fn save(&self, dirs: &Dirs, p: &Pipeline) -> Result<(), ExecError> {
        let path = Self::path(dirs, p);
        let json = serde_json::to_vec_pretty(self).map_err(|e| io(&path, e))?;
        crate::fsutil::write_atomic(&path, &json).map_err(|e| io(&path, e))
    }
}

fn io(path: &Path, e: impl std::fmt::Display) -> ExecError {
    ExecError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn slurm_dir(dirs: &Dirs, p: &Pipeline) -> PathBuf {
    dirs.runs.join(&p.name).join("slurm")
}

/// A task in the queue: its job id (`ARRAY_TASK`) and state.
#[derive(Debug, Clone, PartialEq)]
pub struct Queued {
    pub job: String,
    pub state: String,
}

/// Our tasks in the queue, by (job name, task index).
pub type Queue = HashMap<(String, usize), Queued>;

/// States in which a task may still compute (anything else has ended).
const ACTIVE: &[&str] = &[
    "PENDING",
    "RUNNING",
    "CONFIGURING",
    "COMPLETING",
    "SUSPENDED",
    "REQUEUED",
    "REQUEUE_HOLD",
    "REQUEUE_FED",
    "RESIZING",
    "SIGNALING",
    "STAGE_OUT",
];

fn run_command(cmd: &mut Command) -> Result<String, ExecError> {
    let shown = format!("{cmd:?}").replace('"', "");
    let out = cmd.output().map_err(|e| ExecError::Scheduler {
        command: shown.clone(),
        message: format!("{e} (is Slurm installed and on PATH?)"),
    })?;
    if !out.status.success() {
        return Err(ExecError::Scheduler {
            command: shown,
            message: format!(
                "{}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The user's array tasks whose job names start with `prefix`, one `squeue` call (`-r` lists every
/// pending task of an array on its own line).
pub fn queue(prefix: &str) -> Result<Queue, ExecError> {
    let text = run_command(Command::new("squeue").args(["--me", "-h", "-r", "-o", "%i|%T|%j"]))?;
    Ok(parse_queue(&text, prefix))
}

fn parse_queue(text: &str, prefix: &str) -> Queue {
    let mut q = Queue::new();
    for line in text.lines() {
        let mut f = line.trim().splitn(3, '|');
        let (Some(id), Some(state), Some(name)) = (f.next(), f.next(), f.next()) else {
            continue;
        };
        if !name.starts_with(prefix) {
            continue;
        }
        let Some((_, task)) = id.split_once('_') else {
            continue;
        };
        let Ok(task) = task.parse::<usize>() else {
            continue;
        };
        q.insert(
            (name.to_string(), task),
            Queued {
                job: id.to_string(),
                state: state.to_string(),
            },
        );
    }
    q
}

fn job_prefix(p: &Pipeline) -> String {
    format!("mwm-{}-", p.name)
}

/// Single-quotes `s` for a POSIX shell.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// What an ended task's job says about itself (`scontrol` keeps it for `MinJobAge`, 300 s by
/// default); empty once Slurm has forgotten it.
fn ended_state(job: &str) -> String {
    let Ok(text) = run_command(Command::new("scontrol").args(["-o", "show", "job", job])) else {
        return String::new();
    };
    let field = |k: &str| {
        text.split_whitespace()
            .find_map(|w| w.strip_prefix(k))
            .map(str::to_string)
    };
    match (field("JobState="), field("ExitCode=")) {
        (Some(s), Some(c)) => format!(" {s} (exit {c})"),
        (Some(s), None) => format!(" {s}"),
        _ => String::new(),
    }
}

/// The sbatch options of a stage's arrays (without `--array`, name and output).
fn sbatch_options(r: &SlurmResources, settings: &SlurmSettings) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(x) = &r.partition {
        v.push(format!("--partition={x}"));
    }
    if let Some(x) = &r.account {
        v.push(format!("--account={x}"));
    }
    if let Some(x) = &r.time {
        v.push(format!("--time={x}"));
    }
    if let Some(x) = &r.memory {
        v.push(format!("--mem={x}"));
    }
    v.push(format!("--cpus-per-task={}", r.cpus.unwrap_or(1)));
    v.extend(settings.sbatch.iter().cloned());
    v
}

/// One array as `plan --executor slurm` shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedArray {
    pub stage: String,
    /// Array tasks and the instances they compute.
    pub tasks: usize,
    pub instances: usize,
    /// `0-N%limit`.
    pub array: String,
    pub sbatch: Vec<String>,
    /// Stages whose instances must be stored before this array is submitted.
    pub after: Vec<String>,
}

/// Arrays of `tasks` tasks: chunks of at most `size`.
fn chunks(tasks: usize, size: usize) -> Vec<usize> {
    let size = size.max(1);
    let mut v = vec![size; tasks / size];
    if tasks % size > 0 {
        v.push(tasks % size);
    }
    v
}

/// What `run --executor slurm` would submit for the instances in `todo` (neither stored nor
/// queued), assuming every input finishes: per stage, its arrays.
pub fn plan_arrays(p: &Pipeline, todo: &[bool]) -> Vec<PlannedArray> {
    let settings = &p.executor.slurm;
    let mut out = Vec::new();
    for (si, s) in p.stages.iter().enumerate() {
        let n = p
            .instances
            .iter()
            .enumerate()
            .filter(|(i, x)| x.stage == si && todo[*i])
            .count();
        if n == 0 {
            continue;
        }
        let r = p.slurm_resources(si);
        let pack = r.pack.unwrap_or(1);
        let tasks = n.div_ceil(pack);
        let mut left = n;
        for t in chunks(tasks, settings.array_size.min(settings.max_jobs)) {
            let inst = left.min(t * pack);
            left -= inst;
            out.push(PlannedArray {
                stage: s.name.clone(),
                tasks: t,
                instances: inst,
                array: format!("0-{}%{}", t - 1, settings.array_limit),
                sbatch: sbatch_options(&r, settings),
                after: s.inputs.iter().map(|&u| p.stages[u].name.clone()).collect(),
            });
        }
    }
    out
}

/// Where an instance stands in a Slurm run.
#[derive(Debug, Clone)]
enum State {
    Todo,
    InQueue {
        name: String,
        task: usize,
        job: Option<String>,
        log: PathBuf,
    },
    Done(Outcome),
}

/// Seconds an entry took to compute, from its `meta.json`.
fn entry_seconds(store: &Store, kind: &str, key: &str) -> f64 {
    std::fs::read_to_string(store.entry_dir(kind, key).join("meta.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Meta>(&t).ok())
        .map_or(0.0, |m| m.finished_unix - m.started_unix)
}

/// The submission token: unique per run process and call.
fn token() -> String {
    static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let t = (now_unix() * 1e6) as u64;
    let h = blake3::hash(format!("{t}-{}-{n}", std::process::id()).as_bytes());
    h.to_hex()[..10].to_string()
}

/// Choices of a Slurm run beyond the pipeline file.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    pub only: Vec<String>,
    pub force: Vec<String>,
}

struct Submitter<'a> {
    p: &'a Pipeline,
    dirs: &'a Dirs,
    job: &'a JobCommand,
    ledger: Ledger,
}

impl Submitter<'_> {
    /// Submits `group` (instances of one stage) as one array of `group.len() / pack` tasks.
    fn submit(
        &mut self,
        si: usize,
        group: &[usize],
        forced: bool,
        states: &mut [State],
        observer: &dyn Observer,
    ) -> Result<(), ExecError> {
        let p = self.p;
        let settings = &p.executor.slurm;
        let stage = &p.stages[si];
        let r = p.slurm_resources(si);
        let pack = r.pack.unwrap_or(1);
        let dir = slurm_dir(self.dirs, p);
        let logs = dir.join("logs");
        std::fs::create_dir_all(&logs).map_err(|e| io(&logs, e))?;
        let name = format!("{}{}-{}", job_prefix(p), stage.name, token());
        let tasks: Vec<&[usize]> = group.chunks(pack).collect();
        let mut lines = String::new();
        for t in &tasks {
            let pairs: Vec<(&str, &str)> = t
                .iter()
                .map(|&i| (p.instances[i].id.as_str(), p.instances[i].key.as_str()))
                .collect();
            lines.push_str(&serde_json::to_string(&pairs).map_err(|e| io(&dir, e))?);
            lines.push('\n');
        }
        let list = dir.join(format!("{name}.tasks"));
        crate::fsutil::write_atomic(&list, lines.as_bytes()).map_err(|e| io(&list, e))?;
        let script = dir.join(format!("{name}.sh"));
        crate::fsutil::write_atomic(
            &script,
            self.script(&list, forced, r.cpus.unwrap_or(1)).as_bytes(),
        )
        .map_err(|e| io(&script, e))?;
        let now = now_unix();
        for (task, t) in tasks.iter().enumerate() {
            for &i in *t {
                let log = logs.join(format!("{name}_{task}.out"));
                self.ledger.submitted.insert(
                    p.instances[i].key.clone(),
                    Submitted {
                        instance: p.instances[i].id.clone(),
                        name: name.clone(),
                        task,
                        job: None,
                        log: log.clone(),
                        submitted_unix: now,
                    },
                );
                states[i] = State::InQueue {
                    name: name.clone(),
                    task,
                    job: None,
                    log,
                };
            }
        }
        // Recorded before submitting: a run killed in between finds the job by its name.
        self.ledger.save(self.dirs, p)?;
        let t0 = std::time::Instant::now();
        let mut cmd = Command::new("sbatch");
        cmd.arg("--parsable")
            .arg(format!("--job-name={name}"))
            .arg(format!(
                "--array=0-{}%{}",
                tasks.len() - 1,
                settings.array_limit
            ))
            .arg(format!(
                "--output={}",
                logs.join(format!("{name}_%a.out")).display()
            ))
            .arg(format!("--chdir={}", self.job.cwd.display()))
            .args(sbatch_options(&r, settings))
            .arg(&script);
        match run_command(&mut cmd) {
            Ok(out) => {
                let job = out.trim().split(';').next().unwrap_or("").to_string();
                for &i in group {
                    if let Some(s) = self.ledger.submitted.get_mut(&p.instances[i].key) {
                        s.job = Some(job.clone());
                    }
                    if let State::InQueue { job: j, .. } = &mut states[i] {
                        *j = Some(job.clone());
                    }
                }
                self.ledger.save(self.dirs, p)?;
                observer.note(&format!(
                    "submitted {} instances of {} as job {job} (array 0-{}%{}, {} per task; sbatch took {:.2} s)",
                    group.len(),
                    stage.name,
                    tasks.len() - 1,
                    settings.array_limit,
                    pack,
                    t0.elapsed().as_secs_f64()
                ));
                Ok(())
            }
            Err(e) => {
                for &i in group {
                    self.ledger.submitted.remove(&p.instances[i].key);
                    let o = Outcome::Failed {
                        message: format!("could not submit: {e}"),
                        log: exec::write_log(self.dirs, p, &p.instances[i].id, &e.to_string()),
                    };
                    observer.finished(&p.instances[i].id, &o);
                    states[i] = State::Done(o);
                }
                self.ledger.save(self.dirs, p)
            }
        }
    }

    /// The batch script of an array: setup lines, then `mwm-pipe exec` on the task's line.
    fn script(&self, list: &Path, forced: bool, cpus: usize) -> String {
        let j = self.job;
        let mut s = String::from(
            "#!/bin/bash\n# Written by mwm-pipe run --executor slurm.\nset -euo pipefail\n",
        );
        for line in &self.p.executor.slurm.setup {
            s.push_str(line);
            s.push('\n');
        }
        let mut args = vec![
            shell_quote(&j.binary.display().to_string()),
            "--data".into(),
            shell_quote(&j.data.display().to_string()),
            "--reports".into(),
            shell_quote(&self.dirs.reports.display().to_string()),
            "exec".into(),
            shell_quote(&j.file.display().to_string()),
        ];
        for o in &j.overrides {
            args.push("--set".into());
            args.push(shell_quote(o));
        }
        if forced {
            args.push("--force".into());
        }
        args.push(format!("-j {cpus}"));
        args.push("--tasks".into());
        args.push(shell_quote(&list.display().to_string()));
        args.push("--task \"$SLURM_ARRAY_TASK_ID\"".into());
        s.push_str("exec ");
        s.push_str(&args.join(" "));
        s.push('\n');
        s
    }
}

/// Runs the pipeline's missing instances as Slurm jobs; afterwards, like the local executor,
/// writes `state.json`, the manifests and published files.
pub fn run(
    p: &Pipeline,
    dirs: &Dirs,
    job: &JobCommand,
    opts: &SlurmOptions,
    observer: &dyn Observer,
) -> Result<Summary, ExecError> {
    let start = std::time::Instant::now();
    let only = exec::stage_indices(p, &opts.only, "only")?;
    let force = exec::stage_indices(p, &opts.force, "force")?;
    let wanted = exec::selection(p, &only);
    let store = Store::new(&dirs.store);
    let settings = &p.executor.slurm;
    let prefix = job_prefix(p);
    let ledger = Ledger::load(dirs, p);
    let mut q = if ledger.submitted.is_empty() {
        Queue::new()
    } else {
        queue(&prefix)?
    };
    let n = p.instances.len();
    let mut states: Vec<State> = vec![State::Todo; n];
    let mut adopted = 0usize;
    for i in 0..n {
        if !wanted[i] {
            continue;
        }
        let inst = &p.instances[i];
        let kind = p.stages[inst.stage].kind.kind();
        let forced = force.contains(&inst.stage);
        if let Some(s) = ledger.submitted.get(&inst.key) {
            if let Some(t) = q.get(&(s.name.clone(), s.task)) {
                if ACTIVE.contains(&t.state.as_str()) {
                    adopted += 1;
                    states[i] = State::InQueue {
                        name: s.name.clone(),
                        task: s.task,
                        job: Some(t.job.clone()),
                        log: s.log.clone(),
                    };
                    continue;
                }
            }
        }
        if !forced && store.exists(kind, &inst.key) {
            let o = Outcome::Cached;
            observer.finished(&inst.id, &o);
            states[i] = State::Done(o);
        }
    }
    if adopted > 0 {
        observer.note(&format!(
            "{adopted} instances are still queued from an earlier run: waiting for them (not submitting them again)"
        ));
    }
    let mut sub = Submitter {
        p,
        dirs,
        job,
        ledger,
    };
    let poll = std::time::Duration::from_secs_f64(settings.poll_seconds);
    let mut squeue_errors = 0;
    loop {
        // Skip what lost an input; submit what has all its inputs, as room in the queue allows.
        let mut ready: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for i in 0..n {
            if !wanted[i] || !matches!(states[i], State::Todo) {
                continue;
            }
            let inputs = &p.instances[i].inputs;
            if let Some(&bad) = inputs.iter().find(|&&j| {
                matches!(
                    states[j],
                    State::Done(Outcome::Failed { .. } | Outcome::Skipped { .. })
                )
            }) {
                let o = Outcome::Skipped {
                    because: format!("input {} did not complete", p.instances[bad].id),
                };
                observer.finished(&p.instances[i].id, &o);
                states[i] = State::Done(o);
                continue;
            }
            if inputs.iter().all(|&j| {
                matches!(
                    states[j],
                    State::Done(Outcome::Ran { .. } | Outcome::Cached)
                )
            }) {
                ready.entry(p.instances[i].stage).or_default().push(i);
            }
        }
        let queued_tasks: std::collections::HashSet<(String, usize)> = states
            .iter()
            .filter_map(|s| match s {
                State::InQueue { name, task, .. } => Some((name.clone(), *task)),
                _ => None,
            })
            .collect();
        let mut room = settings.max_jobs.saturating_sub(queued_tasks.len());
        // Wait for a quarter of the queue to be free rather than trickling one-task arrays in as
        // single tasks end (unless fewer tasks are wanted).
        let min_array = (settings.max_jobs / 4).max(1);
        for (si, group) in ready {
            let pack = p.slurm_resources(si).pack.unwrap_or(1);
            let forced = force.contains(&si);
            let mut rest = group.as_slice();
            while !rest.is_empty() && room >= min_array.min(rest.len().div_ceil(pack)) {
                let tasks = rest.len().div_ceil(pack).min(room).min(settings.array_size);
                let take = (tasks * pack).min(rest.len());
                sub.submit(si, &rest[..take], forced, &mut states, observer)?;
                room -= tasks;
                rest = &rest[take..];
            }
        }
        if !states.iter().any(|s| matches!(s, State::InQueue { .. })) {
            break;
        }
        std::thread::sleep(poll);
        q = match queue(&prefix) {
            Ok(q) => {
                squeue_errors = 0;
                q
            }
            // A busy controller may time out now and then; keep the last view for a while.
            Err(e) if squeue_errors < 10 => {
                squeue_errors += 1;
                observer.warning("squeue", &format!("{e} (retrying)"));
                continue;
            }
            Err(e) => return Err(e),
        };
        for (i, state) in states.iter_mut().enumerate() {
            let State::InQueue {
                name,
                task,
                job,
                log,
            } = &*state
            else {
                continue;
            };
            if q.get(&(name.clone(), *task))
                .is_some_and(|t| ACTIVE.contains(&t.state.as_str()))
            {
                continue;
            }
            let inst = &p.instances[i];
            let kind = p.stages[inst.stage].kind.kind();
            let o = if store.exists(kind, &inst.key) {
                Outcome::Ran {
                    seconds: entry_seconds(&store, kind, &inst.key),
                }
            } else {
                let id = q
                    .get(&(name.clone(), *task))
                    .map(|t| t.job.clone())
                    .or_else(|| job.as_ref().map(|j| format!("{j}_{task}")))
                    .unwrap_or_else(|| format!("{name}[{task}]"));
                let mut message = format!(
                    "Slurm job {id} ended{} without storing the instance",
                    ended_state(&id)
                );
                let own = log_path(dirs, p, &inst.id);
                if own.is_file() {
                    message.push_str(&format!(" (its error: {})", own.display()));
                }
                Outcome::Failed {
                    message,
                    log: Ok(log.clone()),
                }
            };
            observer.finished(&inst.id, &o);
            *state = State::Done(o);
        }
    }
    let outcomes: Vec<(usize, Outcome)> = states
        .into_iter()
        .enumerate()
        .filter_map(|(i, s)| match s {
            State::Done(o) => Some((i, o)),
            _ => None,
        })
        .collect();
    let bookkeeping = exec::finish(p, dirs, observer).err().map(|e| e.to_string());
    Ok(Summary {
        outcomes,
        seconds: start.elapsed().as_secs_f64(),
        bookkeeping,
    })
}

/// The instances of line `task` of a task list (`[[id, key], …]` per line).
pub fn task_line(list: &Path, task: usize) -> Result<Vec<(String, String)>, ExecError> {
    let text = std::fs::read_to_string(list).map_err(|e| io(list, e))?;
    let line = text.lines().nth(task).ok_or_else(|| {
        io(
            list,
            format!("has {} tasks, no task {task}", text.lines().count()),
        )
    })?;
    serde_json::from_str(line).map_err(|e| io(list, format!("line {}: {e}", task + 1)))
}

/// What `plan --executor slurm` says about instances already in the queue.
pub fn queued_instances(p: &Pipeline, dirs: &Dirs) -> Result<HashMap<String, String>, ExecError> {
    let ledger = Ledger::load(dirs, p);
    if ledger.submitted.is_empty() {
        return Ok(HashMap::new());
    }
    let q = queue(&job_prefix(p))?;
    Ok(ledger
        .submitted
        .iter()
        .filter_map(|(key, s)| {
            q.get(&(s.name.clone(), s.task))
                .filter(|t| ACTIVE.contains(&t.state.as_str()))
                .map(|t| (key.clone(), format!("{} {}", t.job, t.state)))
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_lines_of_other_pipelines_and_plain_jobs_are_ignored() {
        let text = "12_0|RUNNING|mwm-q-train-abc\n12_1|PENDING|mwm-q-train-abc\n13|RUNNING|mwm-q-x\n14_0|RUNNING|mwm-other-t\n";
        let q = parse_queue(text, "mwm-q-");
        assert_eq!(q.len(), 2);
        assert_eq!(q[&("mwm-q-train-abc".to_string(), 1)].state, "PENDING");
        assert_eq!(q[&("mwm-q-train-abc".to_string(), 0)].job, "12_0");
    }

    #[test]
    fn arrays_are_cut_at_the_array_size() {
        assert_eq!(chunks(2500, 1000), vec![1000, 1000, 500]);
        assert_eq!(chunks(3, 1000), vec![3]);
        assert_eq!(chunks(0, 10), Vec::<usize>::new());
    }

    #[test]
    fn shell_quoting_survives_quotes() {
        assert_eq!(shell_quote("a'b c"), r"'a'\''b c'");
    }
}
