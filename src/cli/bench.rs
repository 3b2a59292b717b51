//! `mwm-pipe bench …`: throughput measurements, printed with the CPU they ran on.

use super::pipeline::{load_pipeline, PipelineArgs};
use anyhow::{bail, Context, Result};
use clap::Subcommand;
use mwm_pipe::agent::params::TrainParams;
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::{EnvConfig, Variant};
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::stage::InputInstance;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Measure throughput.
#[derive(Subcommand)]
pub enum Command {
    Env(EnvArgs),
    Strategies(StrategiesArgs),
    Report(ReportArgs),
    Train(TrainArgs),
}

pub fn run(command: Command, dirs: &Dirs) -> Result<ExitCode> {
    match command {
        Command::Env(args) => env(args),
        Command::Strategies(args) => strategies(args),
        Command::Report(args) => report(args, dirs),
        Command::Train(args) => train(args),
    }
}

/// Single-core env steps per second: one env, and a batch of envs, random actions.
#[derive(clap::Args)]
pub struct EnvArgs {
    #[arg(long, default_value_t = Variant::NorthPoster)]
    variant: Variant,
    #[arg(long, default_value_t = 100)]
    envs: usize,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

fn env(args: EnvArgs) -> Result<ExitCode> {
    let EnvArgs {
        variant,
        envs,
        seconds,
        json,
    } = args;
    if envs == 0 {
        bail!("--envs must be at least 1");
    }
    // At most an hour per measurement (a larger value would overflow the timer).
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        bail!("--seconds must be a positive number of seconds, at most 3600");
    }
    let b = mwm_pipe::bench::bench_env(
        EnvConfig::new(variant.layout()),
        variant.name(),
        envs,
        Duration::from_secs_f64(seconds),
    );
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!("env {} (one core, random actions)", b.variant);
        println!(
            "  1 env:          {:>12.0} steps/s",
            b.single_env_steps_per_s
        );
        println!(
            "  {} batched envs: {:>12.0} steps/s = {:.0}× the reference Python env's {}",
            b.batched_envs,
            b.batched_steps_per_s,
            b.ratio_to_reference,
            mwm_pipe::bench::reference_label(
                b.reference_steps_per_s,
                mwm_pipe::bench::REFERENCE_ENV_STEPS_PER_S_AMD_EPYC
            )
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Strategy analysis speed (one core): rollout-collect of 8 checkpoints × 100 evaluation
/// episodes, and the default classifier on 10,000 episodes.
#[derive(clap::Args)]
pub struct StrategiesArgs {
    /// Repetitions; the best is reported.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// A train or checkpoint store entry (data/store/…/KEY) whose first 8 checkpoints to time;
    /// default: a barely trained agent (the slow case: most episodes run 202 steps).
    #[arg(long)]
    from: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

fn strategies(args: StrategiesArgs) -> Result<ExitCode> {
    let StrategiesArgs {
        repeats,
        from,
        json,
    } = args;
    mwm_pipe::agent::set_torch_threads(1);
    let b =
        mwm_pipe::bench::bench_strategies(repeats, from.as_deref()).map_err(anyhow::Error::msg)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "rollout-collect, {} checkpoints × 100 evaluation episodes ({} poses, success rate {:.2}): {:.3} s",
            b.rollout_checkpoints, b.rollout_poses, b.success_rate, b.rollout_8x100_seconds
        );
        println!(
            "classify 10,000 episodes (features + forest): {:.3} s (fitting the forest on the labelled set: {:.2} s)",
            b.classify_10k_seconds, b.fit_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Report drawing speed (one core): the report stage of a pipeline over its stored inputs,
/// replicated to `--agents` agents, with an empty figure cache and with every figure cached.
#[derive(clap::Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// The report stage to time (default: the pipeline's first).
    #[arg(long)]
    stage: Option<String>,
    /// Replicate the stored inputs until this many agents (train inputs).
    #[arg(long, default_value_t = 280)]
    agents: usize,
    #[arg(long)]
    json: bool,
}

fn report(args: ReportArgs, dirs: &Dirs) -> Result<ExitCode> {
    let ReportArgs {
        pipeline: ref args,
        ref stage,
        agents,
        json,
    } = args;
    let p = load_pipeline(args)?;
    let report = p
        .instances
        .iter()
        .find(|i| {
            let s = &p.stages[i.stage];
            s.kind.publishes() && stage.as_ref().is_none_or(|n| s.name == *n)
        })
        .with_context(|| format!("{}: no report stage to time", args.file.display()))?;
    let store = mwm_pipe::pipeline::store::Store::new(&dirs.store);
    let mut inputs = Vec::new();
    for &j in &report.inputs {
        let inst = &p.instances[j];
        let kind = p.stages[inst.stage].kind.kind();
        if !store.exists(kind, &inst.key) {
            anyhow::bail!(
                "{} is not in the store: `mwm-pipe run {}` first",
                inst.id,
                args.file.display()
            );
        }
        inputs.push(InputInstance {
            stage: p.stages[inst.stage].name.clone(),
            kind,
            id: inst.id.clone(),
            cell: inst.cell.clone(),
            params: inst.params.clone(),
            key: inst.key.clone(),
            dir: store.entry_dir(kind, &inst.key),
        });
    }
    let b = mwm_pipe::bench::bench_report(&inputs, &report.params, agents)
        .map_err(anyhow::Error::msg)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "report of {} agents ({} inputs), {} figures drawn: {:.2} s from scratch, {:.3} s with every figure cached",
            b.agents, b.inputs, b.figures_drawn, b.draw_seconds, b.cached_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Single-core PPO training throughput with the paper's configuration (batch 1600, 40 minibatch
/// steps per update, environment included).
#[derive(clap::Args)]
pub struct TrainArgs {
    /// native, or tch (libtorch: needs a build with `--features tch`).
    #[arg(long, default_value_t = BackendKind::Native)]
    backend: BackendKind,
    /// Timed updates per agent (after one warm-up update).
    #[arg(long, default_value_t = 20)]
    updates: usize,
    /// Agents trained in lockstep in this one process (seeds 0…agents−1).
    #[arg(long, default_value_t = 1)]
    agents: usize,
    /// Auxiliary tasks of the condition (e.g. faced_wall+quadrant_position).
    #[arg(long, default_value = "none")]
    aux: String,
    #[arg(long)]
    json: bool,
}

fn train(args: TrainArgs) -> Result<ExitCode> {
    let TrainArgs {
        backend,
        updates,
        agents,
        aux,
        json,
    } = args;
    if updates == 0 || agents == 0 {
        bail!("--updates and --agents must be at least 1");
    }
    backend.available()?;
    let config = TrainParams {
        backend,
        aux: mwm_pipe::aux_tasks::AuxTasks(mwm_pipe::aux_tasks::parse_condition(&aux)?),
        ..TrainParams::default()
    }
    .to_config()
    .map_err(|e| anyhow::anyhow!("--aux {aux}: {e}"))?;
    mwm_pipe::agent::set_torch_threads(1);
    let b = mwm_pipe::bench::bench_train(config, updates, agents)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "train {} backend, batch {}, {} agent(s) in lockstep × {} updates (one core): {:.0} env steps/s — a 3M-step agent in {:.0} s; {:.1}× the authors' Python trainer's {}",
            b.backend,
            b.batch,
            b.agents,
            b.updates,
            b.env_steps_per_s,
            b.seconds_per_3m_steps,
            b.ratio_to_reference,
            mwm_pipe::bench::reference_label(
                b.reference_steps_per_s,
                mwm_pipe::bench::REFERENCE_TRAIN_STEPS_PER_S_AMD_EPYC
            )
        );
    }
    Ok(ExitCode::SUCCESS)
}
