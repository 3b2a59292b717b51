//! `mwm-pipe` command line: parses arguments, calls the library, prints results.

mod cli;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use mwm_pipe::agent::BackendKind;
use mwm_pipe::analysis::model::{Grouping, Method};
use mwm_pipe::analysis::representation::MapNames;
use mwm_pipe::analysis::strategy::Strategy;
use mwm_pipe::maze::replay::TOLERANCE;
use mwm_pipe::maze::starts::{to_csv, StartSet};
use mwm_pipe::maze::{Revision, Variant};
use mwm_pipe::pipeline::resources::ExecutorKind;
use std::path::PathBuf;
use std::process::ExitCode;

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
pub struct PipelineArgs {
    /// Pipeline file (YAML).
    pub file: PathBuf,
    /// Override a stage parameter: `--set train.total_steps=1e5`.
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    pub set: Vec<String>,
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
        /// Plan for this executor (default: the pipeline's `executor`, else local); slurm shows
        /// the job arrays `run` would submit.
        #[arg(long)]
        executor: Option<ExecutorKind>,
        /// Check stored entries by every file's BLAKE3 (reads the whole store entry) instead of by
        /// their sizes, so an entry edited in place shows as damaged.
        #[arg(long)]
        verify: bool,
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
    },
    /// Compute exactly the given instances (what a Slurm job runs), under the same per-key lock as
    /// `run`; manifests are left to `run`.
    Exec {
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
    },
    /// Per-stage counts of cached, missing, stale and damaged instances.
    Status {
        #[command(flatten)]
        pipeline: PipelineArgs,
        /// Check stored entries by every file's BLAKE3 instead of by their sizes.
        #[arg(long)]
        verify: bool,
    },
    /// A stage's instances with their matrix values and store folders.
    Show {
        #[command(flatten)]
        pipeline: PipelineArgs,
        stage: String,
        /// Also print every table file's path.
        #[arg(long)]
        paths: bool,
        /// Also print the stage kind's tables with their column types.
        #[arg(long)]
        schema: bool,
    },
    /// Every parameter of a stage kind (or of all kinds): type, default and what it does.
    Params {
        /// A stage kind, e.g. train or checkpoint; none = every kind.
        kind: Option<String>,
    },
    /// Remove store entries that no pipeline references (files given, or all of pipelines/*.yaml).
    Gc {
        files: Vec<PathBuf>,
        /// Only list what would be removed.
        #[arg(long)]
        dry_run: bool,
    },
    /// Check every store entry (or those the pipeline files reference) against the sizes and
    /// BLAKE3 hashes its meta.json records, and list what in the store is no entry; changes
    /// nothing; exit 1 naming each damaged entry or stray item and why.
    Verify {
        /// Pipeline files whose entries to check; none: the whole store.
        files: Vec<PathBuf>,
    },
    /// The maze environment: replay reference traces, draw the arena, print start sets.
    #[command(subcommand)]
    Env(EnvCommand),
    /// Train one agent and write its tables (curve, episodes, checkpoints, obs_rms) as Parquet.
    Train {
        /// Training parameters, e.g. `--set variant=north_poster --set aux=faced_wall --set seed=3`
        /// (defaults are the paper's; `mwm-pipe params train` lists them all).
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
    /// Redraw a pipeline's report stages from what the store holds, running nothing upstream
    /// (only figures whose inputs or style changed are drawn again); or `report curves`.
    Report(ReportArgs),
    /// Measure throughput.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Analyses of single tables (classify trajectories or animal tracks, score activations,
    /// evaluate the strategy classifier, labelling sheets) and replays of data recorded from the
    /// reference implementation.
    #[command(subcommand)]
    Tool(ToolCommand),
}

/// `N` comma-separated numbers.
fn parse_floats<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{p}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("expected {N} comma-separated numbers, got {}", v.len()))
}

#[derive(Subcommand)]
enum ToolCommand {
    /// Replay PPO updates recorded from the reference training code (tests/fixtures/golden-update
    /// format): weights, Adam moments, logged losses and returns after each update; exit 0 iff every
    /// weight lands within 1e-5.
    ReplayUpdate {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// native, or tch (libtorch: needs a build with `--features tch`).
        #[arg(long, default_value = "native")]
        backend: BackendKind,
    },
    /// Replay rollout collections recorded from the reference: envs seeded as recorded, the recorded
    /// weights and actions; exit 0 iff observations, rewards, values, log-probs and hidden states
    /// are within 1e-5 and every mask agrees.
    ReplayRollout {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Environment code revision of the recording (the fixtures were recorded at ppo_aux HEAD).
        #[arg(long, default_value = "ppo_aux", value_parser = parse_revision)]
        revision: Revision,
        /// native, or tch (libtorch: needs a build with `--features tch`).
        #[arg(long, default_value = "native")]
        backend: BackendKind,
    },
    /// Draw a labelling sample from trajectory tables (rollout-collect's `trajectories`): its
    /// episodes as one table, contact sheets of their §G.2 images, and a labels.csv to fill in
    /// (docs/labelling.md).
    LabelSheets {
        #[arg(long = "trajectories", required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        /// Episodes to draw, spread evenly over the tables' checkpoints.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Images per contact sheet (5 per row).
        #[arg(long, default_value_t = 20)]
        per_sheet: usize,
        /// Only episodes that §G.4's rules put in this class (to find examples of a rare class; label
        /// them by looking all the same).
        #[arg(long)]
        candidates: Option<Strategy>,
        /// Earlier samples (their episodes.parquet) whose episodes are not drawn again.
        #[arg(long, num_args = 1..)]
        exclude: Vec<PathBuf>,
        /// Folder for episodes.parquet, sheet-NN.png and labels.csv (an existing labels.csv is kept).
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit each strategy classifier on the labelled set's training part and score it on the
    /// held-out third: 5-class and spatial accuracy, confusion matrix.
    StrategyEval {
        /// A labelled set folder (episodes.parquet, labels.csv); default: the shipped one.
        #[arg(long)]
        labels: Option<PathBuf>,
        /// List the held-out episodes each method gets wrong.
        #[arg(long)]
        errors: bool,
        /// hash (a third held out by a hash of each episode's origin), agent (leave-one-agent-out
        /// folds: each holds out every episode of one agent) or condition (leave-one-condition-out).
        #[arg(long, default_value = "hash", value_parser = ["hash", "agent", "condition"])]
        group: String,
        /// Print the results as one JSON document.
        #[arg(long)]
        json: bool,
    },
    /// Merge labelled samples (folders holding episodes.parquet and a labels CSV) into one labelled
    /// set, episodes renumbered in order; unlabelled episodes are dropped.
    LabelMerge {
        #[arg(required = true)]
        samples: Vec<PathBuf>,
        /// The labels file's name inside each folder.
        #[arg(long, default_value = "labels.csv")]
        labels: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Classify the episodes of a trajectory table into the five strategies of §G.1: one row per
    /// episode (episode, class, spatial, confidence). With --labels, score against hand labels.
    Classify {
        /// Columns episode (i64), t (i64, 0 = start), x, y, heading (f64), action (i64, null at t = 0),
        /// reward (f64, 1.0 on the goal step, null at t = 0); extra columns are ignored.
        #[arg(long)]
        trajectories: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
        /// forest (the default: best on held-out labels) or rules (§G.4's decision list, tuned);
        /// both fitted on the labelled set shipped in data/reference/labels/.
        #[arg(long, default_value = "forest")]
        method: Method,
        /// A labels CSV (episode,class,note) to score the classification against.
        #[arg(long)]
        labels: Option<PathBuf>,
        /// Also write every episode's trajectory features (one column each) to this Parquet file.
        #[arg(long)]
        features: Option<PathBuf>,
        /// square (the simulated maze) or circle (animal tracks: columns episode, t, x, y; needs
        /// --center, --radius and --platform; classes of Garthe et al. / Rtrack mapped onto the
        /// paper's, docs/animal_tracks.md).
        #[arg(long, default_value = "square", value_parser = ["square", "circle"])]
        arena: String,
        /// Pool centre `X,Y` (circle).
        #[arg(long, value_parser = parse_floats::<2>, allow_hyphen_values = true)]
        center: Option<[f64; 2]>,
        /// Pool radius (circle).
        #[arg(long)]
        radius: Option<f64>,
        /// Platform `X,Y,R` (circle).
        #[arg(long, value_parser = parse_floats::<3>, allow_hyphen_values = true)]
        platform: Option<[f64; 3]>,
        /// Samples without a position, or with a time that is missing or does not rise (circle):
        /// drop (leave them out, counted in a note), interpolate (fill gaps inside a track on the
        /// straight line), or error (refuse the file).
        #[arg(long, default_value = "drop")]
        missing: mwm_pipe::analysis::trajectory::Missing,
    },
    /// Score the units of a long-format activation table (§I): spatial score (§I.3, ÷100 scale),
    /// direction score (§I.5), Skaggs spatial information and the mean vector length of the
    /// direction tuning; all rows are one pooled set. One output row per unit (docs/representation.md).
    Score {
        /// Columns episode, t (i64), x, y, heading (f64, radians), unit (i64), activation (f64);
        /// extra columns are ignored.
        #[arg(long)]
        activations: PathBuf,
        /// Scores: unit, spatial_score, direction_score, spatial_info, mvl.
        #[arg(long)]
        out: PathBuf,
        /// Also write every unit's maps (unit, kind, cell, value) here.
        #[arg(long)]
        maps: Option<PathBuf>,
        /// weighted (Σzg/Σg: the paper's maps) or literal ((1/N)Σzg: its formula as printed).
        #[arg(long, default_value = "weighted")]
        spatial_map: String,
        /// gaussian_truncated (e^(−d²/(2σ²)) over the steps where it exceeds 0.1, 0 where none
        /// does: the script that computed the paper's heatmaps) or exponential (e^(−d/σ) over
        /// every step: §I.2's text).
        #[arg(long, default_value = "gaussian_truncated")]
        spatial_kernel: String,
        /// σ of the spatial kernel, arena units [default: 10 gaussian_truncated, 20 exponential].
        #[arg(long)]
        spatial_sigma: Option<f64>,
        /// smoothed (§I.4: angle-sorted Gaussian smoothing, σ = 3 samples) or kernel.
        #[arg(long, default_value = "smoothed")]
        direction_map: String,
        /// σ of the direction kernel, radians (with --direction-map kernel).
        #[arg(long, default_value_t = 0.2)]
        direction_sigma: f64,
    },
}

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct ReportArgs {
    #[command(subcommand)]
    command: Option<ReportCommand>,
    /// Pipeline file (YAML) whose report stages to draw.
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// Override a stage parameter, as for `run`: `--set report.title=…`.
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    set: Vec<String>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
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
        /// Trace files in the reference-trace format (tests/fixtures/golden/README.md).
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
pub struct RenderArgs {
    /// Variant name (e.g. north_poster, 4_wall_colors).
    #[arg(long)]
    pub variant: Variant,
    /// Output file, .png or .svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Agent position and heading (radians).
    #[arg(long, default_value_t = 150.0)]
    pub x: f64,
    #[arg(long, default_value_t = 150.0)]
    pub y: f64,
    #[arg(long, default_value_t = std::f64::consts::FRAC_PI_2, allow_negative_numbers = true)]
    pub theta: f64,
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
    /// Strategy analysis speed (one core): rollout-collect of 8 checkpoints × 100 evaluation
    /// episodes, and the default classifier on 10,000 episodes.
    Strategies {
        /// Repetitions; the best is reported.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// A train or checkpoint store entry (data/store/…/KEY) whose first 8 checkpoints to time;
        /// default: a barely trained agent (the slow case: most episodes run 202 steps).
        #[arg(long)]
        from: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Report drawing speed (one core): the report stage of a pipeline over its stored inputs,
    /// replicated to `--agents` agents, with an empty figure cache and with every figure cached.
    Report {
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
    },
    /// Single-core PPO training throughput with the paper's configuration (batch 1600, 40 minibatch
    /// steps per update, environment included).
    Train {
        /// native, or tch (libtorch: needs a build with `--features tch`).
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
    // SIGINT / SIGTERM: remove this process's temporaries and exit 130 / 143 (before any thread).
    if let Err(e) = mwm_pipe::interrupt::install() {
        eprintln!("warning: cannot install the SIGINT/SIGTERM handlers: {e}");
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
        Command::Plan {
            pipeline,
            json,
            executor,
            verify,
        } => cli::pipeline::plan(
            &pipeline,
            &dirs,
            json,
            executor,
            cli::pipeline::check_of(verify),
        ),
        Command::Run {
            pipeline,
            jobs,
            only,
            force,
            quiet,
            snapshot_every,
            executor,
            tensorboard,
        } => {
            if !(snapshot_every.is_finite() && snapshot_every >= 0.0) {
                anyhow::bail!(
                    "--snapshot-every {snapshot_every}: expected a non-negative number of seconds"
                );
            }
            let opts = mwm_pipe::pipeline::exec::RunOptions {
                jobs,
                only,
                force,
                snapshot_every: std::time::Duration::from_secs_f64(snapshot_every),
                upstream: true,
                tensorboard,
            };
            cli::pipeline::run_pipeline(&pipeline, &dirs, &opts, quiet, executor)
        }
        Command::Exec {
            pipeline,
            instances,
            tasks,
            task,
            force,
            jobs,
            snapshot_every,
        } => {
            if !(snapshot_every.is_finite() && snapshot_every >= 0.0) {
                anyhow::bail!(
                    "--snapshot-every {snapshot_every}: expected a non-negative number of seconds"
                );
            }
            let tasks = match (&tasks, task) {
                (Some(list), Some(n)) => Some((list.as_path(), n)),
                (Some(_), None) => anyhow::bail!("--tasks needs --task N (or SLURM_ARRAY_TASK_ID)"),
                (None, _) => None,
            };
            cli::pipeline::exec_instances(
                &pipeline,
                &dirs,
                &instances,
                tasks,
                force,
                jobs,
                std::time::Duration::from_secs_f64(snapshot_every),
            )
        }
        Command::Status { pipeline, verify } => {
            cli::pipeline::status(&pipeline, &dirs, cli::pipeline::check_of(verify))
        }
        Command::Verify { files } => cli::pipeline::verify(&files, &dirs),
        Command::Show {
            pipeline,
            stage,
            paths,
            schema,
        } => cli::pipeline::show(&pipeline, &dirs, &stage, paths, schema),
        Command::Params { kind } => cli::pipeline::params(kind.as_deref()),
        Command::Gc { files, dry_run } => cli::pipeline::gc(&files, &dirs, dry_run),
        Command::Env(EnvCommand::Replay {
            files,
            tolerance,
            revision,
        }) => cli::env::replay(&files, revision, tolerance),
        Command::Env(EnvCommand::Render(args)) => cli::env::render(&args),
        Command::Env(EnvCommand::Starts { set }) => {
            print!("{}", to_csv(&set.generate()));
            Ok(ExitCode::SUCCESS)
        }
        Command::Train {
            set,
            out,
            quiet,
            seeds,
        } => cli::train::train(&set, &out, quiet, &seeds),
        Command::Report(ReportArgs {
            command: Some(ReportCommand::Curves { series, out, title }),
            ..
        }) => cli::train::report_curves(&series, &out, &title),
        Command::Report(ReportArgs {
            command: None,
            file,
            set,
            quiet,
        }) => {
            let pipeline = PipelineArgs {
                file: file.context("a pipeline file is required")?,
                set,
            };
            cli::pipeline::report(&pipeline, &dirs, quiet)
        }
        Command::Bench(BenchCommand::Env {
            variant,
            envs,
            seconds,
            json,
        }) => cli::env::bench_env(variant, envs, seconds, json),
        Command::Bench(BenchCommand::Train {
            backend,
            updates,
            agents,
            aux,
            json,
        }) => cli::train::bench_train(backend, updates, agents, &aux, json),
        Command::Bench(BenchCommand::Report {
            pipeline,
            stage,
            agents,
            json,
        }) => cli::pipeline::bench_report(&pipeline, &dirs, stage.as_deref(), agents, json),
        Command::Bench(BenchCommand::Strategies {
            repeats,
            from,
            json,
        }) => cli::train::bench_strategies(repeats, from.as_deref(), json),
        Command::Tool(ToolCommand::ReplayUpdate { files, backend }) => {
            cli::tool::replay_update(&files, backend)
        }
        Command::Tool(ToolCommand::ReplayRollout {
            files,
            revision,
            backend,
        }) => cli::tool::replay_rollout(&files, revision, backend),
        Command::Tool(ToolCommand::LabelSheets {
            files,
            episodes,
            seed,
            per_sheet,
            candidates,
            exclude,
            out,
        }) => cli::tool::label_sheets(
            &files, episodes, seed, per_sheet, candidates, &exclude, &out,
        ),
        Command::Tool(ToolCommand::StrategyEval {
            labels,
            errors,
            group,
            json,
        }) => {
            let group = match group.as_str() {
                "agent" => Some(Grouping::Agent),
                "condition" => Some(Grouping::Condition),
                _ => None,
            };
            cli::tool::strategy_eval(labels.as_deref(), errors, group, json)
        }
        Command::Tool(ToolCommand::LabelMerge {
            samples,
            labels,
            out,
        }) => cli::tool::label_merge(&samples, &labels, &out),
        Command::Tool(ToolCommand::Classify {
            trajectories,
            out,
            arena,
            center: Some(center),
            radius: Some(radius),
            platform: Some(platform),
            missing,
            ..
        }) if arena == "circle" => cli::tool::classify_animal(
            &trajectories,
            out.as_deref(),
            &cli::tool::PoolArgs {
                center,
                radius,
                platform,
            },
            missing,
        ),
        Command::Tool(ToolCommand::Classify { arena, .. }) if arena == "circle" => Err(
            anyhow::anyhow!("--arena circle needs --center X,Y, --radius R and --platform X,Y,R"),
        ),
        Command::Tool(ToolCommand::Score {
            activations,
            out,
            maps,
            spatial_map,
            spatial_kernel,
            spatial_sigma,
            direction_map,
            direction_sigma,
        }) => cli::tool::score(
            &activations,
            &out,
            maps.as_deref(),
            // One pooled set: the ways of combining sets do not apply.
            &MapNames {
                spatial_map: &spatial_map,
                spatial_kernel: &spatial_kernel,
                spatial_sigma,
                direction_map: &direction_map,
                direction_sigma,
                ..MapNames::default()
            },
        ),
        Command::Tool(ToolCommand::Classify {
            trajectories,
            out,
            method,
            labels,
            features,
            ..
        }) => cli::tool::classify(
            &trajectories,
            out.as_deref(),
            method,
            labels.as_deref(),
            features.as_deref(),
        ),
    }
}
