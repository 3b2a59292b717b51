//! `mwm-pipe tool label-sheets`.

use super::refuse_overwrites;
use crate::cli::output::{output_file, output_folder, written};
use anyhow::{Context, Result};
use mwm_pipe::analysis::images::{contact_sheet, trajectory_image, Image};
use mwm_pipe::analysis::labels;
use mwm_pipe::analysis::strategy::{features, Rules, Strategy};
use mwm_pipe::analysis::trajectory::{read_episodes, Schema};
use mwm_pipe::fsutil::write_atomic;
use mwm_pipe::table::Table;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Draw a labelling sample from trajectory tables (rollout-collect's `trajectories`): its
/// episodes as one table, contact sheets of their §G.2 images, and a labels.csv to fill in
/// (docs/labelling.md).
#[derive(clap::Args)]
pub struct Args {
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
}

/// `tool label-sheets`: a labelling sample, its contact sheets and a labels template.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        files,
        episodes: n,
        seed,
        per_sheet,
        candidates,
        exclude,
        out,
    } = args;
    // The one file of the sample that could replace an input: the contact sheets are PNG (no
    // Parquet input can be one) and an existing labels.csv is kept.
    let sample_path = out.join("episodes.parquet");
    let inputs: Vec<(&str, &Path)> = files
        .iter()
        .map(|f| ("--trajectories", f.as_path()))
        .chain(exclude.iter().map(|f| ("--exclude", f.as_path())))
        .collect();
    output_folder("--out", &out)?;
    refuse_overwrites(&inputs, &[("--out", &sample_path)])?;
    let mut tables = Vec::new();
    for f in &files {
        let t = Table::read_parquet(f)?;
        tables.push((source_name(f, &t), t));
    }
    // Episodes already drawn into earlier samples: (source, update, source episode).
    let mut drawn: Vec<(String, u64, i64)> = Vec::new();
    for f in &exclude {
        let t = Table::read_parquet(f)?;
        let (src, upd, ep, step) = (
            t.strs("source")?,
            t.u64s("update")?,
            t.i64s("source_episode")?,
            t.i64s("t")?,
        );
        for r in (0..t.num_rows()).filter(|&r| step[r] == 0) {
            drawn.push((src[r].clone(), upd[r], ep[r]));
        }
    }
    let rules = Rules::default();
    let keep = |source: &str, update: u64, ep: &mwm_pipe::analysis::trajectory::Episode| {
        !drawn
            .iter()
            .any(|(s, u, e)| s == source && *u == update && *e == ep.episode)
            && candidates.is_none_or(|c| rules.classify(&features(ep)).strategy == c)
    };
    let sample = labels::sample(&tables, n, seed, &keep)?;
    let episodes = read_episodes(&sample, None, Schema::Agent, "sample")?;
    written(
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display())),
    )?;
    let mut csv = format!("{}\n", labels::LABELS_HEADER);
    for ep in &episodes {
        csv.push_str(&format!("{},,\n", ep.episode));
    }
    let per_sheet = per_sheet.max(1);
    for (k, chunk) in episodes.chunks(per_sheet).enumerate() {
        let tiles: Vec<(String, Image)> = chunk
            .iter()
            .map(|ep| (format!("#{}", ep.episode), trajectory_image(ep)))
            .collect();
        let sheet = contact_sheet(&tiles, 5);
        let path = output_file("--out", &out.join(format!("sheet-{k:02}.png")))?;
        written(
            write_atomic(&path, &sheet.png())
                .with_context(|| format!("cannot write {}", path.display())),
        )?;
    }
    written(sample.write_parquet(&output_file("--out", &sample_path)?))?;
    let labels_path = out.join("labels.csv");
    if labels_path.exists() {
        println!("kept the existing {}", labels_path.display());
    } else {
        let at = output_file("--out", &labels_path)?;
        written(
            write_atomic(&at, csv.as_bytes())
                .with_context(|| format!("cannot write {}", at.display())),
        )?;
    }
    println!(
        "{} episodes from {} tables: {}/episodes.parquet, {} contact sheets, labels template {}",
        episodes.len(),
        tables.len(),
        out.display(),
        episodes.len().div_ceil(per_sheet),
        labels_path.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// A name for a trajectory table: its run's condition and seed (from the train params recorded in
/// its metadata), else the file name.
fn source_name(file: &Path, t: &Table) -> String {
    match (
        t.meta("param.aux"),
        t.meta("param.seed"),
        t.meta("param.variant"),
    ) {
        (Some(aux), Some(seed), Some(variant)) => format!("{variant}/{aux}/seed={seed}"),
        _ => file.display().to_string(),
    }
}
