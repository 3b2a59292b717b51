//! `mwm-pipe env …`.

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use mwm_pipe::envs::replay::{read_trace_file, replay_episode, TOLERANCE};
use mwm_pipe::maze::starts::{to_csv, StartSet};
use mwm_pipe::maze::{Pose, Revision, Variant};
use std::path::PathBuf;
use std::process::ExitCode;

/// The maze environment: replay reference traces, draw the arena, print start sets.
#[derive(Subcommand)]
pub enum Command {
    Replay(ReplayArgs),
    Render(RenderArgs),
    Starts(StartsArgs),
}

pub fn run(command: Command) -> Result<ExitCode> {
    match command {
        Command::Replay(args) => replay(args),
        Command::Render(args) => render(args),
        Command::Starts(args) => {
            print!("{}", to_csv(&args.set.generate()));
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Replay golden traces (JSON Lines) and compare every step with the reference.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// Trace files in the reference-trace format (tests/fixtures/golden/README.md).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Largest accepted absolute deviation.
    #[arg(long, default_value_t = TOLERANCE)]
    tolerance: f64,
    /// Reference code revision to follow: training (the paper's runs) or ppo_aux (later HEAD).
    #[arg(long, default_value_t = Revision::Training)]
    revision: Revision,
}

fn replay(args: ReplayArgs) -> Result<ExitCode> {
    let ReplayArgs {
        files,
        tolerance,
        revision,
    } = args;
    let (mut episodes, mut steps, mut mismatches, mut max_abs) = (0usize, 0usize, 0usize, 0.0f64);
    for file in &files {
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

/// Draw the arena with the agent and its sight lines (the paper's Fig. 1A / Fig. 2).
#[derive(clap::Args)]
pub struct RenderArgs {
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

fn render(args: RenderArgs) -> Result<ExitCode> {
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
    let target = crate::cli::output::output_file("--out", &args.out)?;
    crate::cli::output::figure_written(mwm_pipe::report::arena::render(
        args.variant,
        pose,
        &target,
    ))
    .with_context(|| format!("rendering {}", args.variant))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Print a fixed start set of Appendix B as CSV (index,x,y,theta).
#[derive(clap::Args)]
pub struct StartsArgs {
    /// evaluation, representation_random or representation_rim.
    #[arg(long = "set")]
    set: StartSet,
}
