//! `mwm-pipe tool classify`: simulated trajectories (`--arena square`) or animal tracks
//! (`--arena circle`).

use super::animal::{self, PoolArgs, WordArgs};
use super::refuse_overwrites;
use crate::cli::output::{output_file, written};
use anyhow::Result;
use mwm_pipe::analysis::classify::{confusion, LabelledSet};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::{Method, Model};
use mwm_pipe::analysis::strategy::{features, Strategy, FEATURE_NAMES};
use mwm_pipe::analysis::trajectory::{read_episodes, Schema};
use mwm_pipe::readers::read_labels;
use mwm_pipe::table::{Column, Table};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Classify the episodes of a trajectory table into the five strategies of §G.1: one row per
/// episode (episode, class, spatial, confidence). With --labels, score against hand labels.
#[derive(clap::Args)]
pub struct Args {
    /// Columns episode (i64), t (i64, 0 = start), x, y, heading (f64), action (i64, null at t = 0),
    /// reward (f64, 1.0 on the goal step, null at t = 0); extra columns are ignored.
    #[arg(long)]
    trajectories: PathBuf,
    #[arg(long)]
    out: Option<PathBuf>,
    /// forest (the default: best on held-out labels) or rules (§G.4's decision list, tuned);
    /// both fitted on the labelled set shipped in data/reference/labels/. Circle: the shipped
    /// rules without --labels; with --labels, forest (the default) or rules (the Gehring decision
    /// list tuned on them) fitted on the labelled tracks.
    #[arg(long)]
    method: Option<Method>,
    /// A labels CSV (episode,class,note) to score the classification against. Circle: hand
    /// labels of tracks (episode, a tag column, an animal column; any vocabulary) to fit a
    /// classifier on, which then calls every track (docs/animal_tracks.md).
    #[arg(long)]
    labels: Option<PathBuf>,
    /// Also write every episode's trajectory features (one column each) to this Parquet file.
    #[arg(long)]
    features: Option<PathBuf>,
    /// square (the simulated maze) or circle (animal tracks: columns episode, t, x, y; needs
    /// --center, --radius and --platform; classes of Garthe et al. / Rtrack, or Gehring et al.,
    /// mapped onto the paper's, docs/animal_tracks.md).
    #[arg(long, default_value = "square", value_parser = ["square", "circle"])]
    arena: String,
    #[command(flatten)]
    pool: PoolArgs,
    #[command(flatten)]
    words: WordArgs,
}

pub fn run(args: Args) -> Result<ExitCode> {
    if args.arena != "circle" {
        return classify(args);
    }
    animal::classify(
        &args.trajectories,
        args.out.as_deref(),
        args.features.as_deref(),
        args.labels.as_deref(),
        args.method,
        &args.pool,
        &args.words,
    )
}

/// `tool classify`: one row per episode (episode, class, spatial, confidence); with `labels`, the
/// accuracy and confusion matrix against them.
fn classify(args: Args) -> Result<ExitCode> {
    let Args {
        trajectories,
        out,
        method,
        labels: labels_csv,
        features: features_out,
        ..
    } = args;
    let method = method.unwrap_or(Method::Forest);
    let (trajectories, out) = (trajectories.as_path(), out.as_deref());
    let (labels_csv, features_out) = (labels_csv.as_deref(), features_out.as_deref());
    let inputs: Vec<(&str, &Path)> = std::iter::once(("--trajectories", trajectories))
        .chain(labels_csv.map(|l| ("--labels", l)))
        .collect();
    let outputs: Vec<(&str, &Path)> = out
        .map(|o| ("--out", o))
        .into_iter()
        .chain(features_out.map(|f| ("--features", f)))
        .collect();
    refuse_overwrites(&inputs, &outputs)?;
    let origin = trajectories.display().to_string();
    let table = Table::read_parquet(trajectories)?;
    let episodes = read_episodes(&table, None, Schema::Agent, &origin)?;
    let model = shipped_model(method)?;
    let labelled = model.classify(&episodes);
    if let Some(path) = labels_csv {
        let truth = read_labels(path)?;
        let predicted: Vec<Strategy> = labelled.iter().map(|(_, l)| l.strategy).collect();
        let c = confusion(&truth, &episodes, &predicted);
        println!(
            "{} labelled episodes: 5-class accuracy {:.1} %, spatial vs non-spatial {:.1} %",
            c.total(),
            100.0 * c.accuracy(),
            100.0 * c.spatial_accuracy()
        );
        print!("{}", c.render());
    }
    if let Some(path) = features_out {
        let mut t = Table::new("features").with(
            "episode",
            Column::I64(episodes.iter().map(|e| e.episode).collect()),
        );
        for (k, name) in FEATURE_NAMES.iter().enumerate() {
            t = t.with(
                name,
                Column::F64(labelled.iter().map(|(f, _)| f.values()[k]).collect()),
            );
        }
        written(t.write_parquet(&output_file("--features", path)?))?;
    }
    if let Some(out) = out {
        let result = Table::new("strategies")
            .with(
                "episode",
                Column::I64(episodes.iter().map(|e| e.episode).collect()),
            )
            .with(
                "class",
                Column::Str(
                    labelled
                        .iter()
                        .map(|(_, l)| l.strategy.label().to_string())
                        .collect(),
                ),
            )
            .with(
                "spatial",
                Column::Bool(
                    labelled
                        .iter()
                        .map(|(_, l)| l.strategy.is_spatial())
                        .collect(),
                ),
            )
            .with(
                "confidence",
                Column::F64(labelled.iter().map(|(_, l)| l.confidence).collect()),
            )
            .with_meta("method", method.name());
        written(result.write_parquet(&output_file("--out", out)?))?;
        println!(
            "{} episodes classified into {}",
            episodes.len(),
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `method` fitted on every episode of the shipped labelled set (the strategy-model stage's
/// defaults).
fn shipped_model(method: Method) -> Result<Model> {
    let set = LabelledSet::shipped()?;
    let fs: Vec<_> = set.episodes.iter().map(features).collect();
    Ok(Model::fit(
        method,
        &fs,
        &set.labels,
        &ForestParams::default(),
    )?)
}
