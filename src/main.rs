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
    /// Data folder (store and run manifests).
    #[arg(long, global = true, default_value = "data", env = "MWM_PIPE_DATA")]
    data: PathBuf,
    /// Where report stages publish figures and index.html.
    #[arg(
        long,
        global = true,
        default_value = "reports",
        env = "MWM_PIPE_REPORTS"
    )]
    reports: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
struct PipelineArgs {
    /// Pipeline file (YAML).
    file: PathBuf,
    /// Override a stage parameter: `--set train.total_steps=1e5`.
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    set: Vec<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Say what `run` would compute and why (cached / missing / stale with the reason).
    Plan {
        #[command(flatten)]
        pipeline: PipelineArgs,
        /// One JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a pipeline: compute every instance the store does not hold, in dependency order.
    Run {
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
    },
    /// Per-stage counts of cached, missing and stale instances.
    Status {
        #[command(flatten)]
        pipeline: PipelineArgs,
    },
    /// A stage's instances with their matrix values and store folders.
    Show {
        #[command(flatten)]
        pipeline: PipelineArgs,
        stage: String,
        /// Also print every table file's path.
        #[arg(long)]
        paths: bool,
    },
    /// Remove store entries that no pipeline references (files given, or all of pipelines/*.yaml).
    Gc {
        files: Vec<PathBuf>,
        /// Only list what would be removed.
        #[arg(long)]
        dry_run: bool,
    },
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
        /// Train these seeds in lockstep in this one process, into `OUT/seed=<s>/`.
        #[arg(long, value_delimiter = ',')]
        seeds: Vec<u32>,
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
    // Like other Unix tools, end quietly when the reader of stdout goes away (`mwm-pipe plan … | head`).
    // SAFETY: resetting a signal disposition to its default at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    let dirs = mwm_pipe::pipeline::exec::Dirs::under(&cli.data, &cli.reports);
    match cli.command {
        Command::Plan { pipeline, json } => plan(&pipeline, &dirs, json),
        Command::Run {
            pipeline,
            jobs,
            only,
            force,
            quiet,
        } => run_pipeline(&pipeline, &dirs, jobs, only, force, quiet),
        Command::Status { pipeline } => status(&pipeline, &dirs),
        Command::Show {
            pipeline,
            stage,
            paths,
        } => show(&pipeline, &dirs, &stage, paths),
        Command::Gc { files, dry_run } => gc(&files, &dirs, dry_run),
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
        Command::Train {
            set,
            out,
            quiet,
            seeds,
        } => train(&set, &out, quiet, &seeds),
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
            agents,
            aux,
            json,
        }) => bench_train(backend, updates, agents, &aux, json),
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

fn bench_train(
    backend: BackendKind,
    updates: usize,
    agents: usize,
    aux: &str,
    json: bool,
) -> Result<ExitCode> {
    if updates == 0 || agents == 0 {
        bail!("--updates and --agents must be at least 1");
    }
    let config = PpoConfig {
        backend,
        aux_tasks: mwm_pipe::aux_tasks::parse_condition(aux)?,
        ..PpoConfig::default()
    };
    tch::set_num_threads(1);
    let b = mwm_pipe::bench::bench_train(config, updates, agents)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!(
            "train {} backend, batch {}, {} agent(s) in lockstep × {} updates (one core): {:.0} env steps/s — a 3M-step agent in {:.0} s, {:.1}x the authors' Python trainer (~{:.0} steps/s)",
            b.backend,
            b.batch,
            b.agents,
            b.updates,
            b.env_steps_per_s,
            b.seconds_per_3m_steps,
            b.ratio_to_reference,
            mwm_pipe::bench::REFERENCE_TRAIN_STEPS_PER_S
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn train(set: &[String], out: &std::path::Path, quiet: bool, seeds: &[u32]) -> Result<ExitCode> {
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
    if !seeds.is_empty() {
        let configs: Vec<PpoConfig> = seeds
            .iter()
            .map(|&seed| PpoConfig {
                seed,
                ..config.clone()
            })
            .collect();
        let mut progress = cli::CliProgress::new(&format!("train {} seeds", seeds.len()), quiet);
        let runs = mwm_pipe::agent::run::train_lockstep(&configs, &mut progress)?;
        progress.finish();
        for (seed, run) in seeds.iter().zip(&runs) {
            let dir = out.join(format!("seed={seed}"));
            run.write(&dir)?;
            let last = mwm_pipe::agent::run::final_mean_length(&run.episodes, 100_000)?;
            println!(
                "seed {seed}: mean episode length over the last 100k steps: {last:.1}; tables in {}",
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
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

fn load_pipeline(args: &PipelineArgs) -> Result<mwm_pipe::pipeline::Pipeline> {
    let overrides = args
        .set
        .iter()
        .map(|s| {
            s.parse::<mwm_pipe::pipeline::Override>()
                .map_err(anyhow::Error::msg)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(mwm_pipe::pipeline::load_file(&args.file, &overrides)?)
}

fn statuses(
    p: &mwm_pipe::pipeline::Pipeline,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
) -> Vec<mwm_pipe::pipeline::plan::Status> {
    use mwm_pipe::pipeline::{plan, store::Store};
    let state = plan::RunState::load(&dirs.runs, &p.name);
    plan::plan(p, &Store::new(&dirs.store), &state)
}

fn plan(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    json: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::plan::Status;
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs);
    let count = |l: &str| st.iter().filter(|s| s.label() == l).count();
    if json {
        let instances: Vec<serde_json::Value> = p
            .instances
            .iter()
            .zip(&st)
            .map(|(i, s)| {
                serde_json::json!({
                    "instance": i.id,
                    "stage": p.stages[i.stage].name,
                    "key": i.key,
                    "status": s.label(),
                    "reasons": match s { Status::Stale(r) => r.clone(), _ => vec![] },
                })
            })
            .collect();
        let v = serde_json::json!({
            "pipeline": p.name,
            "instances": instances,
            "totals": {"cached": count("cached"), "missing": count("missing"), "stale": count("stale")},
        });
        println!("{v}");
    } else {
        let mut out = String::new();
        for (i, s) in p.instances.iter().zip(&st) {
            let why = match s {
                Status::Stale(r) => format!("  ({})", r.join("; ")),
                _ => String::new(),
            };
            out.push_str(&format!("{:<8} {}{why}\n", s.label(), i.id));
        }
        print!("{out}");
        println!(
            "{} instances: {} cached, {} missing, {} stale",
            st.len(),
            count("cached"),
            count("missing"),
            count("stale")
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn run_pipeline(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    jobs: usize,
    only: Vec<String>,
    force: Vec<String>,
    quiet: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Outcome, RunOptions};
    let p = load_pipeline(args)?;
    tch::set_num_threads(1);
    let display = cli::RunDisplay::new(p.instances.len() as u64, quiet);
    let summary = exec::run(&p, dirs, &RunOptions { jobs, only, force }, &display)?;
    display.finish();
    let ran = summary.count(|o| matches!(o, Outcome::Ran { .. }));
    let cached = summary.count(|o| matches!(o, Outcome::Cached));
    let failed = summary.count(|o| matches!(o, Outcome::Failed { .. }));
    let skipped = summary.count(|o| matches!(o, Outcome::Skipped { .. }));
    for (i, o) in &summary.outcomes {
        if let Outcome::Failed { message, log } = o {
            eprintln!(
                "failed: {}: {message}\n  log: {}",
                p.instances[*i].id,
                log.display()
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
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn status(args: &PipelineArgs, dirs: &mwm_pipe::pipeline::exec::Dirs) -> Result<ExitCode> {
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs);
    println!(
        "{:<20} {:>8} {:>8} {:>8} {:>8}",
        "stage", "kind", "cached", "missing", "stale"
    );
    for (si, s) in p.stages.iter().enumerate() {
        let mine: Vec<&mwm_pipe::pipeline::plan::Status> = p
            .instances
            .iter()
            .zip(&st)
            .filter(|(i, _)| i.stage == si)
            .map(|(_, s)| s)
            .collect();
        let c = |l: &str| mine.iter().filter(|s| s.label() == l).count();
        println!(
            "{:<20} {:>8} {:>8} {:>8} {:>8}",
            s.name,
            s.kind.kind(),
            c("cached"),
            c("missing"),
            c("stale")
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn show(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    stage: &str,
    paths: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::store::Store;
    let p = load_pipeline(args)?;
    let si = p
        .stages
        .iter()
        .position(|s| s.name == stage)
        .with_context(|| {
            format!(
                "no stage `{stage}` in {} (stages: {})",
                p.file,
                p.stages
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
    let store = Store::new(&dirs.store);
    let kind = p.stages[si].kind.kind();
    for inst in p.instances.iter().filter(|i| i.stage == si) {
        let dir = store.entry_dir(kind, &inst.key);
        let cell: Vec<String> = inst.cell.iter().map(|(a, v)| format!("{a}={v}")).collect();
        let state = if store.exists(kind, &inst.key) {
            dir.display().to_string()
        } else {
            "(not computed)".into()
        };
        println!("{}\t{}\t{}", inst.id, cell.join(","), state);
        if paths && store.exists(kind, &inst.key) {
            let meta: mwm_pipe::pipeline::store::Meta =
                serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json"))?)?;
            for t in &meta.tables {
                println!("\t{}", dir.join(&t.name).display());
            }
        }
    }
    println!(
        "manifest: {}",
        dirs.runs
            .join(&p.name)
            .join(format!("{stage}.parquet"))
            .display()
    );
    Ok(ExitCode::SUCCESS)
}

fn gc(files: &[PathBuf], dirs: &mwm_pipe::pipeline::exec::Dirs, dry_run: bool) -> Result<ExitCode> {
    use mwm_pipe::pipeline::store::Store;
    let files: Vec<PathBuf> = if files.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir("pipelines")
            .context(
                "gc without files reads pipelines/*.yaml, but there is no pipelines/ folder here",
            )?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "yml"))
            .collect();
        v.sort();
        v
    } else {
        files.to_vec()
    };
    let mut referenced = std::collections::BTreeSet::new();
    for f in &files {
        let p = mwm_pipe::pipeline::load_file(f, &[])?;
        for i in &p.instances {
            referenced.insert((p.stages[i.stage].kind.kind().to_string(), i.key.clone()));
        }
    }
    let store = Store::new(&dirs.store);
    let mut removed = 0;
    for (kind, key) in store.entries()? {
        if referenced.contains(&(kind.clone(), key.clone())) {
            continue;
        }
        let dir = store.entry_dir(&kind, &key);
        println!(
            "{} {}",
            if dry_run { "would remove" } else { "removed" },
            dir.display()
        );
        if !dry_run {
            let _lock = store.lock(&kind, &key)?;
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        removed += 1;
    }
    println!(
        "{} {removed} unreferenced entries; {} referenced by {} pipeline files",
        if dry_run { "would remove" } else { "removed" },
        referenced.len(),
        files.len()
    );
    Ok(ExitCode::SUCCESS)
}
