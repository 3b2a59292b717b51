//! `mwm-pipe tool label-merge`.

use super::refuse_overwrites;
use crate::cli::output::{output_file, output_folder, written};
use anyhow::{Context, Result};
use mwm_pipe::analysis::labels;
use mwm_pipe::analysis::strategy::Strategy;
use mwm_pipe::fsutil::write_atomic;
use mwm_pipe::readers::read_labels;
use mwm_pipe::table::Table;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Merge labelled samples (folders holding episodes.parquet and a labels CSV) into one labelled
/// set, episodes renumbered in order; unlabelled episodes are dropped.
#[derive(clap::Args)]
pub struct Args {
    #[arg(required = true)]
    samples: Vec<PathBuf>,
    /// The labels file's name inside each folder.
    #[arg(long, default_value = "labels.csv")]
    labels: String,
    #[arg(long)]
    out: PathBuf,
}

/// `tool label-merge`: labelled samples (folders with episodes.parquet and a labels CSV) into one.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        samples,
        labels: labels_name,
        out,
    } = args;
    let inputs: Vec<(PathBuf, PathBuf)> = samples
        .iter()
        .map(|d| (d.join("episodes.parquet"), d.join(&labels_name)))
        .collect();
    let named: Vec<(&str, &Path)> = inputs
        .iter()
        .flat_map(|(e, l)| [("sample", e.as_path()), ("sample", l.as_path())])
        .collect();
    let (episodes_out, labels_out) = (out.join("episodes.parquet"), out.join("labels.csv"));
    output_folder("--out", &out)?;
    refuse_overwrites(&named, &[("--out", &episodes_out), ("--out", &labels_out)])?;
    let mut parts = Vec::new();
    for dir in &samples {
        let t = Table::read_parquet(&dir.join("episodes.parquet"))?;
        let l = read_labels(&dir.join(&labels_name))?;
        parts.push((t, l));
    }
    let (table, rows) = labels::merge(&parts)?;
    written(
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display())),
    )?;
    written(table.write_parquet(&output_file("--out", &episodes_out)?))?;
    let labels_at = output_file("--out", &labels_out)?;
    written(
        write_atomic(&labels_at, labels::labels_csv(&rows).as_bytes())
            .with_context(|| format!("cannot write {}", labels_at.display())),
    )?;
    let mut counts = [0usize; 5];
    for r in &rows {
        counts[r.strategy.index()] += 1;
    }
    let by: Vec<String> = Strategy::ALL
        .iter()
        .zip(counts)
        .map(|(s, c)| format!("{} {c}", s.label()))
        .collect();
    println!(
        "{} labelled episodes ({}) in {}",
        rows.len(),
        by.join(", "),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
