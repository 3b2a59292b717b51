//! `mwm-pipe run`.

use super::pipeline::{absolute, load_pipeline, registry, statuses, PipelineArgs};
use anyhow::{Context, Result};
use mwm_pipe::pipeline::exec::{Dirs, RunOptions};
use mwm_pipe::pipeline::resources::ExecutorKind;
use mwm_pipe::pipeline::store::Check;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// Run a pipeline: compute every instance the store does not hold, in dependency order.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// Threads to use (instances run in parallel as their declared threads allow).
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    jobs: usize,
    /// Run only these stages (plus what they need).
    #[arg(long)]
    only: Vec<String>,
    /// Recompute these stages even if cached.
    #[arg(long)]
    force: Vec<String>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Seconds between the resumable snapshots long instances save (a killed run resumes from
    /// the last one).
    #[arg(
        long,
        default_value_t = 2.0,
        env = "MWM_PIPE_SNAPSHOT_EVERY",
        value_name = "SECONDS"
    )]
    snapshot_every: f64,
    /// local (threads of this process) or slurm (job arrays; the store must be on a shared
    /// filesystem, docs/slurm.md); default: the pipeline's `executor`, else local.
    #[arg(long)]
    executor: Option<ExecutorKind>,
    /// Write TensorBoard event files of training instances, live, to DIR/<instance>/
    /// (`tensorboard --logdir DIR`); they are not part of the store.
    #[arg(long, value_name = "DIR")]
    tensorboard: Option<std::path::PathBuf>,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let opts = RunOptions {
        jobs: args.jobs,
        only: args.only,
        force: args.force,
        snapshot_every: snapshot_interval(args.snapshot_every)?,
        upstream: true,
        tensorboard: args.tensorboard,
    };
    let p = load_pipeline(&args.pipeline)?;
    run_loaded(p, &args.pipeline, dirs, &opts, args.quiet, args.executor)
}

/// The longest `--snapshot-every`: a billion seconds (31 years) is "only at checkpoints".
const MAX_SNAPSHOT_SECONDS: f64 = 1e9;

/// `--snapshot-every` of `run` and `exec`.
pub fn snapshot_interval(seconds: f64) -> Result<Duration> {
    if !(seconds.is_finite() && (0.0..=MAX_SNAPSHOT_SECONDS).contains(&seconds)) {
        let shown = if seconds.abs() >= 1e6 {
            format!("{seconds:e}")
        } else {
            seconds.to_string()
        };
        anyhow::bail!(
            "--snapshot-every {shown}: expected a number of seconds from 0 to \
             {MAX_SNAPSHOT_SECONDS:e}"
        );
    }
    Ok(Duration::from_secs_f64(seconds))
}

pub fn run_loaded(
    p: mwm_pipe::pipeline::Pipeline,
    args: &PipelineArgs,
    dirs: &Dirs,
    opts: &RunOptions,
    quiet: bool,
    executor: Option<ExecutorKind>,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Outcome};
    mwm_pipe::interrupt::resumable();
    mwm_pipe::agent::set_torch_threads(1);
    let expected = {
        use mwm_pipe::pipeline::estimate;
        let st = statuses(&p, dirs, Check::Sizes);
        let rates = estimate::measured(&dirs.store, &registry());
        p.instances
            .iter()
            .map(|i| i.id.clone())
            .zip(estimate::instance_seconds(&p, &st, &rates))
            .collect()
    };
    let display = super::progress::RunDisplay::with_estimate(
        p.instances.len() as u64,
        quiet,
        expected,
        opts.jobs,
    );
    let summary = match executor.unwrap_or(p.executor.kind) {
        ExecutorKind::Local => exec::run(&p, dirs, opts, &display)?,
        ExecutorKind::Slurm => {
            use mwm_pipe::pipeline::slurm;
            // Jobs start elsewhere: every path they get is absolute.
            let data = absolute(dirs.store.parent().unwrap_or(Path::new("data")))?;
            let reports = absolute(&dirs.reports)?;
            let dirs = Dirs::under(&data, &reports);
            let job = slurm::JobCommand {
                binary: std::env::current_exe().context("locating the mwm-pipe binary")?,
                file: args
                    .file
                    .canonicalize()
                    .with_context(|| format!("resolving {}", args.file.display()))?,
                data,
                overrides: args.set.clone(),
                cwd: std::env::current_dir().context("reading the working folder")?,
            };
            let sopts = slurm::SlurmOptions {
                only: opts.only.clone(),
                force: opts.force.clone(),
            };
            slurm::run(&p, &dirs, &job, &sopts, &display)?
        }
    };
    display.finish();
    let ran = summary.count(|o| matches!(o, Outcome::Ran { .. }));
    let cached = summary.count(|o| matches!(o, Outcome::Cached));
    let failed = summary.count(|o| matches!(o, Outcome::Failed { .. }));
    let skipped = summary.count(|o| matches!(o, Outcome::Skipped { .. }));
    for (i, o) in &summary.outcomes {
        if let Outcome::Failed { message, log } = o {
            eprintln!(
                "failed: {}: {message}\n  {}",
                p.instances[*i].id,
                exec::log_text(log)
            );
        }
    }
    let skipped_text = if skipped > 0 {
        format!(", {skipped} skipped")
    } else {
        String::new()
    };
    println!(
        "{ran} ran, {cached} cached, {failed} failed{skipped_text} in {:.1} s",
        summary.seconds
    );
    if let Some(why) = &summary.bookkeeping {
        eprintln!(
            "error: the run's records (state.json, manifests, published files) were not all \
             written: {why}"
        );
    }
    Ok(if failed > 0 || summary.bookkeeping.is_some() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
