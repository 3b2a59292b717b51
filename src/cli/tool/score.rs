//! `mwm-pipe tool score`.

use super::refuse_overwrites;
use crate::cli::output::{output_file, written};
use anyhow::Result;
use mwm_pipe::analysis::activations::{
    read_activations, score_table_units, MapColumns, ScoreColumns,
};
use mwm_pipe::analysis::representation::{MapNames, MapOptions};
use mwm_pipe::table::Table;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Score the units of a long-format activation table (§I): spatial score (§I.3, ÷100 scale),
/// direction score (§I.5), Skaggs spatial information and the mean vector length of the
/// direction tuning; all rows are one pooled set. One output row per unit (docs/representation.md).
#[derive(clap::Args)]
pub struct Args {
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
}

/// `tool score`: every unit of a long-format activation table, pooled (docs/representation.md).
/// Nothing is written unless every unit scores.
pub fn run(args: Args) -> Result<ExitCode> {
    let (activations, out, maps) = (
        args.activations.as_path(),
        args.out.as_path(),
        args.maps.as_deref(),
    );
    // One pooled set: the ways of combining sets do not apply.
    let names = &MapNames {
        spatial_map: &args.spatial_map,
        spatial_kernel: &args.spatial_kernel,
        spatial_sigma: args.spatial_sigma,
        direction_map: &args.direction_map,
        direction_sigma: args.direction_sigma,
        ..MapNames::default()
    };
    let outputs: Vec<(&str, &Path)> = std::iter::once(("--out", out))
        .chain(maps.map(|m| ("--maps", m)))
        .collect();
    refuse_overwrites(&[("--activations", activations)], &outputs)?;
    let options = MapOptions::parse(names)
        .map_err(|e| anyhow::anyhow!("--{}: {e}", e.param.replace('_', "-")))?;
    let origin = activations.display().to_string();
    let table = Table::read_parquet(activations)?;
    let sets = read_activations(&table, &origin)?;
    let scored = score_table_units(&sets, options);
    let (mut scores, mut map_cols) = (ScoreColumns::default(), MapColumns::default());
    for (unit, m, s) in &scored {
        scores.push(*unit, s);
        if maps.is_some() {
            map_cols.push(*unit, m);
        }
    }
    let steps: usize = sets.groups.iter().map(|(_, s)| s.len()).max().unwrap_or(0);
    let meta = |t: Table| {
        t.with_meta("mwm_pipe.version", env!("CARGO_PKG_VERSION"))
            .with_meta("score.source", origin.clone())
            .with_meta("score.spatial_map", names.spatial_map)
            .with_meta("score.spatial_kernel", options.kernel.to_string())
            .with_meta("score.direction_map", names.direction_map)
    };
    if let Some(path) = maps {
        written(meta(map_cols.into_table()).write_parquet(&output_file("--maps", path)?))?;
    }
    written(meta(scores.into_table()).write_parquet(&output_file("--out", out)?))?;
    println!(
        "scored {} units ({} steps) into {}",
        scored.len(),
        steps,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
