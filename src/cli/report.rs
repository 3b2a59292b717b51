//! `mwm-pipe report FILE` and `mwm-pipe report curves`.

use super::pipeline::{load_pipeline, PipelineArgs};
use super::run::run_loaded;
use anyhow::{Context, Result};
use clap::Subcommand;
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::resources::ExecutorKind;
use std::path::PathBuf;
use std::process::ExitCode;

/// Redraw a pipeline's report stages from what the store holds, running nothing upstream
/// (only figures whose inputs or style changed are drawn again); or `report curves`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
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

// No doc comment: clap would make it the help of `report` itself.
#[derive(Subcommand)]
enum Command {
    /// Learning curves of training runs (§F.1 smoothing), one line and ±1 SD band per series, and
    /// each run's mean episode length over its last 100k steps.
    Curves(CurvesArgs),
}

#[derive(clap::Args)]
struct CurvesArgs {
    /// `LABEL=DIR[,DIR…]`: the output folders of `mwm-pipe train` that form one condition.
    #[arg(long = "series", required = true, value_name = "LABEL=DIRS")]
    series: Vec<String>,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value = "Learning curves")]
    title: String,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    match args.command {
        Some(Command::Curves(curves_args)) => curves(curves_args),
        None => {
            mwm_pipe::interrupt::resumable();
            let pipeline = PipelineArgs {
                file: args.file.context("a pipeline file is required")?,
                set: args.set,
            };
            report(&pipeline, dirs, args.quiet)
        }
    }
}

/// `mwm-pipe report FILE`: the pipeline's report stages from what the store holds; nothing
/// upstream is computed (a report whose inputs are missing is skipped, saying which).
fn report(args: &PipelineArgs, dirs: &Dirs, quiet: bool) -> Result<ExitCode> {
    let p = load_pipeline(args)?;
    let only: Vec<String> = p
        .stages
        .iter()
        .filter(|s| s.kind.publishes())
        .map(|s| s.name.clone())
        .collect();
    if only.is_empty() {
        anyhow::bail!(
            "{}: the pipeline has no report stage (add one of `kind: report`)",
            args.file.display()
        );
    }
    let opts = mwm_pipe::pipeline::exec::RunOptions {
        only,
        upstream: false,
        ..Default::default()
    };
    let mut p = p;
    for note in draw_what_exists(&mut p, dirs) {
        if !quiet {
            eprintln!("{note}");
        }
    }
    run_loaded(p, args, dirs, &opts, quiet, Some(ExecutorKind::Local))
}

/// While a study runs, a report draws from the inputs that exist: each publishing instance keeps
/// the inputs the store holds (and other publishing instances, drawn in the same run), and is
/// keyed anew on them, so a mid-study report is its own store entry and the finished study's
/// report is still computed in full. Returns a note per report that lacks inputs.
fn draw_what_exists(p: &mut mwm_pipe::pipeline::Pipeline, dirs: &Dirs) -> Vec<String> {
    let store = mwm_pipe::pipeline::store::Store::new(&dirs.store);
    let mut notes = Vec::new();
    // Instances are in dependency order: a publishing instance is drawable when one of its inputs
    // is (so a report with nothing computed is left out of the reports that read it).
    let mut drawable = vec![false; p.instances.len()];
    for i in 0..p.instances.len() {
        let s = &p.stages[p.instances[i].stage];
        if !s.kind.publishes() {
            drawable[i] = store.exists(s.kind.kind(), &p.instances[i].key);
            continue;
        }
        let all = p.instances[i].inputs.len();
        let kept: Vec<usize> = p.instances[i]
            .inputs
            .iter()
            .copied()
            .filter(|&j| drawable[j])
            .collect();
        drawable[i] = !kept.is_empty() || all == 0;
        if kept.len() < all && !kept.is_empty() {
            notes.push(format!(
                "{}: drawing from the {} of its {all} inputs that are computed (the study is not \
                 finished)",
                p.instances[i].id,
                kept.len()
            ));
            p.instances[i].inputs = kept;
        }
    }
    p.assign_keys();
    notes
}

fn curves(args: CurvesArgs) -> Result<ExitCode> {
    let CurvesArgs { series, out, title } = args;
    let inputs: Vec<std::path::PathBuf> = series
        .iter()
        .filter_map(|spec| spec.split_once('='))
        .flat_map(|(_, dirs)| dirs.split(','))
        .map(|dir| std::path::Path::new(dir).join("episodes.parquet"))
        .collect();
    let named: Vec<(&str, &std::path::Path)> =
        inputs.iter().map(|p| ("--series", p.as_path())).collect();
    crate::cli::output::refuse_overwrites(&named, &[("--out", &out)])?;
    let target = crate::cli::output::output_file("--out", &out)?;
    use mwm_pipe::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
    use mwm_pipe::table::Table;
    let mut smoothed = Vec::new();
    for spec in &series {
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
        .map(|(label, curves)| mwm_pipe::report::curves::Series {
            label,
            curves,
            dashed: false,
        })
        .collect();
    crate::cli::output::figure_written(mwm_pipe::report::curves::render(
        &plotted,
        &title,
        mwm_pipe::report::curves::SIZE,
        14,
        &target,
    ))?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
