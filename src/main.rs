//! `mwm-pipe` command line: parses arguments, calls the library, prints results.

mod cli;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use mwm_pipe::agent::ppo::PpoConfig;
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::replay::{read_trace_file, replay_episode, TOLERANCE};
use mwm_pipe::maze::starts::{to_csv, StartSet};
use mwm_pipe::maze::{EnvConfig, Pose, Revision, Variant};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "mwm-pipe",
    version,
    about = "Reproduce and extend the Morris Water Maze auxiliary-task RL study from one YAML file"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The maze environment: replay reference traces, draw the arena, print start sets.
    #[command(subcommand)]
    Env(EnvCommand),
    /// Train one agent and write its tables (curve, episodes, checkpoints, obs_rms) as Parquet.
    Train {
        /// Training parameters, e.g. `--set variant=north_poster --set aux=faced_wall --set seed=3`
        /// (defaults are the paper's; see `PpoConfig`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Figures from tables.
    #[command(subcommand)]
    Report(ReportCommand),
    /// Measure throughput.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum ReportCommand {
    /// Learning curves of training runs (§F.1 smoothing), one line and ±1 SD band per series, and
    /// each run's mean episode length over its last 100k steps.
    Curves {
        /// `LABEL=DIR[,DIR…]`: the output folders of `mwm-pipe train` that form one condition.
        #[arg(long = "series", required = true, value_name = "LABEL=DIRS")]
        series: Vec<String>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "Learning curves")]
        title: String,
    },
}

#[derive(Subcommand)]
enum EnvCommand {
    /// Replay golden traces (JSON Lines) and compare every step with the reference.
    Replay {
        /// Trace files in the shared/golden format.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Largest accepted absolute deviation.
        #[arg(long, default_value_t = TOLERANCE)]
        tolerance: f64,
        /// Reference code revision to follow: training (the paper's runs) or ppo_aux (later HEAD).
        #[arg(long, default_value = "training", value_parser = parse_revision)]
        revision: Revision,
    },
    /// Draw the arena with the agent and its sight lines (the paper's Fig. 1A / Fig. 2).
    Render(RenderArgs),
    /// Print a fixed start set of Appendix B as CSV (index,x,y,theta).
    Starts {
        /// evaluation, representation_random or representation_rim.
        #[arg(long = "set")]
        set: StartSet,
    },
}

#[derive(Args)]
struct RenderArgs {
    /// Variant name (e.g. north_poster, 4_wall_colors).
    #[arg(long)]
    variant: Variant,
    /// Output file, .png or .svg.
    #[arg(long)]
    out: PathBuf,
    /// Agent position and heading (radians).
    #[arg(long, default_value_t = 150.0)]
    x: f64,
    #[arg(long, default_value_t = 150.0)]
    y: f64,
    #[arg(long, default_value_t = std::f64::consts::FRAC_PI_2, allow_negative_numbers = true)]
    theta: f64,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Single-core env steps per second: one env, and a batch of envs, random actions.
    Env {
        #[arg(long, default_value = "north_poster")]
        variant: Variant,
        #[arg(long, default_value_t = 100)]
        envs: usize,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Single-core PPO training throughput with the paper's configuration (batch 1600, 40 minibatch
    /// steps per update, environment included).
    Train {
        #[arg(long, default_value = "native")]
        backend: BackendKind,
        /// Timed updates (after one warm-up update).
        #[arg(long, default_value_t = 20)]
        updates: usize,
        /// Auxiliary tasks of the condition (e.g. faced_wall+quadrant_position).
        #[arg(long, default_value = "none")]
        aux: String,
        #[arg(long)]
        json: bool,
    },
}

fn parse_revision(s: &str) -> Result<Revision, String> {
    match s {
        "training" => Ok(Revision::Training),
        "ppo_aux" => Ok(Revision::PpoAux),
        _ => Err(format!(
            "unknown revision `{s}`: expected training or ppo_aux"
        )),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Env(EnvCommand::Replay {
            files,
            tolerance,
            revision,
        }) => replay(&files, revision, tolerance),
        Command::Env(EnvCommand::Render(args)) => render(&args),
        Command::Env(EnvCommand::Starts { set }) => {
            print!("{}", to_csv(&set.generate()));
            Ok(ExitCode::SUCCESS)
        }
        Command::Train { set, out, quiet } => train(&set, &out, quiet),
        Command::Report(ReportCommand::Curves { series, out, title }) => {
            report_curves(&series, &out, &title)
        }
        Command::Bench(BenchCommand::Env {
            variant,
            envs,
            seconds,
            json,
        }) => bench_env(variant, envs, seconds, json),
        Command::Bench(BenchCommand::Train {
            backend,
            updates,
            aux,
            json,
        }) => bench_train(backend, updates, &aux, json),
    }
}

fn replay(files: &[PathBuf], revision: Revision, tolerance: f64) -> Result<ExitCode> {
    let (mut episodes, mut steps, mut mismatches, mut max_abs) = (0usize, 0usize, 0usize, 0.0f64);
    for file in files {
        for ep in read_trace_file(file)? {
            let r = replay_episode(&ep, revision, tolerance);
            println!(
                "{}:{} {:<26} steps {:>3}  max|Δ| obs {:.2e} reward {:.2e} pose {:.2e} aux {:.2e}  mismatches {}{}",
                file.display(),
                r.line,
                r.variant.name(),
                r.steps,
                r.max_obs,
                r.max_reward,
                r.max_pose,
                r.max_aux,
                r.mismatches,
                r.first_mismatch.as_deref().map(|m| format!(" (first: {m})")).unwrap_or_default()
            );
            episodes += 1;
            steps += r.steps;
            mismatches += r.mismatches;
            max_abs = max_abs.max(r.max_abs());
        }
    }
    println!("replayed {episodes} episodes, {steps} steps, max |Δ| = {max_abs:.3e}, mismatches = {mismatches}");
    Ok(if mismatches == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn render(args: &RenderArgs) -> Result<ExitCode> {
    for (v, name) in [(args.x, "--x"), (args.y, "--y")] {
        if !(2.0..=298.0).contains(&v) {
            bail!("{name} {v} is outside the reachable arena [2, 298]");
        }
    }
    if !args.theta.is_finite() {
        bail!("--theta must be a finite angle in radians");
    }
    let pose = Pose {
        x: args.x,
        y: args.y,
        theta: args.theta,
    };
    mwm_pipe::report::arena::render(args.variant, pose, &args.out)
        .with_context(|| format!("rendering {}", args.variant))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn bench_env(variant: Variant, envs: usize, seconds: f64, json: bool) -> Result<ExitCode> {
    if envs == 0 {
        bail!("--envs must be at least 1");
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be a positive number");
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
        println!("env {} (one core, random actions)", b.variant);
        println!(
            "  1 env:          {:>12.0} steps/s",
            b.single_env_steps_per_s
        );
        println!(
            "  {} batched envs: {:>12.0} steps/s  ({:.0}x the reference Python env's ~{:.0} steps/s)",
            b.batched_envs,
            b.batched_steps_per_s,
            b.ratio_to_reference,
            mwm_pipe::bench::REFERENCE_ENV_STEPS_PER_S
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_train(backend: BackendKind, updates: usize, aux: &str, json: bool) -> Result<ExitCode> {
    if updates == 0 {
        bail!("--updates must be at least 1");
    }
    let config = PpoConfig {
        backend,
        aux_tasks: mwm_pipe::aux_tasks::parse_condition(aux)?,
        ..PpoConfig::default()
    };
    tch::set_num_threads(1);
    let b = mwm_pipe::bench::bench_train(config, updates)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!(
            "train {} backend, batch {}, {} updates (one core): {:.0} env steps/s — a 3M-step agent in {:.0} s, {:.1}x the authors' Python trainer (~{:.0} steps/s)",
            b.backend,
            b.batch,
            b.updates,
            b.env_steps_per_s,
            b.seconds_per_3m_steps,
            b.ratio_to_reference,
            mwm_pipe::bench::REFERENCE_TRAIN_STEPS_PER_S
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn train(set: &[String], out: &std::path::Path, quiet: bool) -> Result<ExitCode> {
    let mut config = PpoConfig::default();
    for kv in set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set `{kv}`: expected KEY=VALUE"))?;
        config
            .set(k.trim(), v)
            .with_context(|| format!("--set {kv}"))?;
    }
    config.validate()?;
    tch::set_num_threads(1);
    let mut progress = cli::CliProgress::new(&format!("train seed {}", config.seed), quiet);
    let run = mwm_pipe::agent::run::train(&config, &mut progress)?;
    progress.finish();
    run.write(out)?;
    let last = mwm_pipe::agent::run::final_mean_length(&run.episodes, 100_000)?;
    println!(
        "trained {} updates ({} env steps) at {:.0} steps/s; mean episode length over the last 100k steps: {:.1}; tables in {}",
        config.updates(),
        config.updates() * config.batch(),
        run.steps_per_s,
        last,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn report_curves(series: &[String], out: &std::path::Path, title: &str) -> Result<ExitCode> {
    use mwm_pipe::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
    use mwm_pipe::table::Table;
    let mut smoothed = Vec::new();
    for spec in series {
        let (label, dirs) = spec
            .split_once('=')
            .with_context(|| format!("--series `{spec}`: expected LABEL=DIR[,DIR…]"))?;
        let mut agents = Vec::new();
        let mut finals = Vec::new();
        for dir in dirs.split(',') {
            let path = std::path::Path::new(dir).join("episodes.parquet");
            let t = Table::read_parquet(&path)?;
            finals.push(mwm_pipe::agent::run::final_mean_length(&t, 100_000)?);
            agents.push(EpisodeSeries {
                steps: t.u64s("env_step")?.iter().map(|&s| s as f64).collect(),
                lengths: t.u32s("length")?.iter().map(|&l| f64::from(l)).collect(),
            });
        }
        let n = finals.len() as f64;
        let mean = finals.iter().sum::<f64>() / n;
        let sd = (finals.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / n).sqrt();
        let each: Vec<String> = finals.iter().map(|f| format!("{f:.1}")).collect();
        println!(
            "{label}: mean episode length over the last 100k steps = {mean:.1} ± {sd:.1} (population SD; runs: {})",
            each.join(", ")
        );
        smoothed.push((
            label.to_string(),
            smooth(&agents, PAPER_ALPHA, PAPER_SPACING),
        ));
    }
    let plotted: Vec<mwm_pipe::report::curves::Series> = smoothed
        .iter()
        .map(|(label, curves)| mwm_pipe::report::curves::Series { label, curves })
        .collect();
    mwm_pipe::report::curves::render(&plotted, title, out)?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
