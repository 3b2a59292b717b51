//! `mwm-pipe status`.

use super::pipeline::{check_of, load_pipeline, statuses, PipelineArgs};
use anyhow::Result;
use mwm_pipe::pipeline::exec::Dirs;
use std::process::ExitCode;

/// Per-stage counts of cached, missing, stale and damaged instances.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// Check stored entries by every file's BLAKE3 instead of by their sizes.
    #[arg(long)]
    verify: bool,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let p = load_pipeline(&args.pipeline)?;
    let st = statuses(&p, dirs, check_of(args.verify));
    // Columns as wide as their longest entry: kind names run to 20 characters.
    let wn = p
        .stages
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(5);
    let wk = p
        .stages
        .iter()
        .map(|s| s.kind.kind().len())
        .max()
        .unwrap_or(0)
        .max(4);
    println!(
        "{:<wn$}  {:<wk$} {:>8} {:>8} {:>8} {:>8}",
        "stage", "kind", "cached", "missing", "stale", "damaged"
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
            "{:<wn$}  {:<wk$} {:>8} {:>8} {:>8} {:>8}",
            s.name,
            s.kind.kind(),
            c("cached"),
            c("missing"),
            c("stale"),
            c("damaged")
        );
    }
    Ok(ExitCode::SUCCESS)
}
