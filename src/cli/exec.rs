//! `mwm-pipe exec`.

use super::pipeline::{load_pipeline, PipelineArgs};
use super::run::snapshot_interval;
use anyhow::{Context, Result};
use mwm_pipe::pipeline::exec::Dirs;
use std::path::PathBuf;
use std::process::ExitCode;

/// Compute exactly the given instances (what a Slurm job runs), under the same per-key lock as
/// `run`; manifests are left to `run`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// An instance id as `plan` prints it, e.g. `train[seed=0,aux=none]`.
    #[arg(long = "instance", value_name = "ID")]
    instances: Vec<String>,
    /// A task list written by `run --executor slurm` (one JSON line of [id, key] pairs per task).
    #[arg(long)]
    tasks: Option<PathBuf>,
    /// Which line of --tasks (0-based).
    #[arg(long, env = "SLURM_ARRAY_TASK_ID")]
    task: Option<usize>,
    /// Recompute even if stored.
    #[arg(long)]
    force: bool,
    /// Threads an instance may use.
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    jobs: usize,
    #[arg(
        long,
        default_value_t = 2.0,
        env = "MWM_PIPE_SNAPSHOT_EVERY",
        value_name = "SECONDS"
    )]
    snapshot_every: f64,
}

/// `mwm-pipe exec`: computes the given instances (or line `task` of a Slurm task list) one after
/// the other, as `run` would, without writing manifests (the `run` that submitted them does).
pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Observer, Outcome};
    mwm_pipe::interrupt::resumable();
    let snapshot_every = snapshot_interval(args.snapshot_every)?;
    let tasks = match (&args.tasks, args.task) {
        (Some(list), Some(n)) => Some((list.as_path(), n)),
        (Some(_), None) => anyhow::bail!("--tasks needs --task N (or SLURM_ARRAY_TASK_ID)"),
        (None, _) => None,
    };
    let p = load_pipeline(&args.pipeline)?;
    mwm_pipe::agent::set_torch_threads(args.jobs.max(1));
    let mut wanted: Vec<(String, Option<String>)> =
        args.instances.iter().map(|i| (i.clone(), None)).collect();
    if let Some((list, task)) = tasks {
        wanted.extend(
            mwm_pipe::pipeline::slurm::task_line(list, task)?
                .into_iter()
                .map(|(i, k)| (i, Some(k))),
        );
    }
    anyhow::ensure!(
        !wanted.is_empty(),
        "nothing to compute: give --instance ID or --tasks FILE --task N"
    );
    let mut picked = Vec::new();
    for (id, key) in &wanted {
        let i = p
            .instances
            .iter()
            .position(|x| x.id == *id)
            .with_context(|| {
                format!(
                    "{}: no instance `{id}` (see `mwm-pipe plan {}`)",
                    p.file, p.file
                )
            })?;
        if let Some(k) = key {
            anyhow::ensure!(
                p.instances[i].key == *k,
                "{id} has key {} in {} now, but was submitted with key {k}: the pipeline file (or a \
                 stage version) changed since; run `mwm-pipe run` again",
                p.instances[i].key,
                p.file
            );
        }
        picked.push(i);
    }
    let display = super::progress::RunDisplay::new(picked.len() as u64, false);
    let mut failed = 0;
    for i in picked {
        let o = exec::execute(&p, dirs, i, args.force, snapshot_every, None, &display);
        display.finished(&p.instances[i].id, &o);
        match &o {
            Outcome::Cached => println!("cached {}", p.instances[i].id),
            Outcome::Failed { .. } => failed += 1,
            Outcome::Ran { .. } | Outcome::Skipped { .. } => {}
        }
    }
    display.finish();
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
