//! `mwm-pipe tool classify`: simulated trajectories (`--arena square`) or animal tracks
//! (`--arena circle`).

use super::refuse_overwrites;
use crate::cli::output::{output_file, written};
use anyhow::{Context, Result};
use mwm_pipe::analysis::animal::{classify_timed_track, AnimalStrategy, Pool};
use mwm_pipe::analysis::classify::{confusion, LabelledSet};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::{Method, Model};
use mwm_pipe::analysis::strategy::{features, Strategy, FEATURE_NAMES};
use mwm_pipe::analysis::trajectory::{read_episodes, read_tracks, Missing, Reach, Repairs, Schema};
use mwm_pipe::readers::read_labels;
use mwm_pipe::table::{Column, Table};
use std::collections::BTreeMap;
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

pub fn run(args: Args) -> Result<ExitCode> {
    if args.arena != "circle" {
        return classify(args);
    }
    let (Some(center), Some(radius), Some(platform)) = (args.center, args.radius, args.platform)
    else {
        anyhow::bail!("--arena circle needs --center X,Y, --radius R and --platform X,Y,R");
    };
    classify_animal(
        &args.trajectories,
        args.out.as_deref(),
        &PoolArgs {
            center,
            radius,
            platform,
        },
        args.missing,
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

/// The round pool of `--arena circle`.
struct PoolArgs {
    center: [f64; 2],
    radius: f64,
    platform: [f64; 3],
}

/// `tool classify --arena circle`: animal tracks (episode, t, x, y, optionally time) into the
/// animal-research vocabulary, mapped onto the paper's classes (docs/animal_tracks.md). Missing
/// samples are handled by `missing` and counted in a note and in the output's metadata; a track
/// left with fewer than 2 samples is `unknown`.
fn classify_animal(
    trajectories: &Path,
    out: Option<&Path>,
    pool: &PoolArgs,
    missing: Missing,
) -> Result<ExitCode> {
    refuse_overwrites(
        &[("--trajectories", trajectories)],
        &out.map(|o| ("--out", o)).into_iter().collect::<Vec<_>>(),
    )?;
    let origin = trajectories.display().to_string();
    let table = Table::read_parquet(trajectories)?;
    let [px, py, pr] = pool.platform;
    let pool = Pool::new(pool.center, pool.radius, [px, py], pr)
        .context("--center/--radius/--platform")?;
    // A position beyond twice the radius from the centre is not the animal in the pool.
    let reach = Reach {
        centre: pool.center(),
        max: 2.0 * pool.radius(),
    };
    let (tracks, repairs) = read_tracks(&table, &origin, missing, Some(reach))?;
    let mut cols = (vec![], vec![], vec![], vec![], vec![]);
    let mut too_short = Vec::new();
    for track in &tracks {
        let poses: Vec<[f64; 2]> = track
            .x
            .iter()
            .zip(&track.y)
            .map(|(&x, &y)| [x, y])
            .collect();
        let (class, spatial, confidence, strategy) = if poses.len() < 2 {
            too_short.push(track.episode.to_string());
            let u = AnimalStrategy::Unknown;
            (u.paper_class(), u.is_spatial(), 0.0, u.name())
        } else {
            let l = classify_timed_track(&pool, &poses, track.time.as_deref())
                .with_context(|| format!("{origin}: episode {}", track.episode))?;
            (l.paper_class, l.spatial, l.confidence, l.strategy.name())
        };
        cols.0.push(track.episode);
        cols.1.push(class.to_string());
        cols.2.push(spatial);
        cols.3.push(confidence);
        cols.4.push(strategy.to_string());
    }
    let n = cols.0.len();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for s in &cols.4 {
        *counts.entry(s.clone()).or_default() += 1;
    }
    let policy = missing.name();
    if let Some(out) = out {
        let target = output_file("--out", out)?;
        let table = Table::new("strategies")
            .with("episode", Column::I64(cols.0))
            .with("class", Column::Str(cols.1))
            .with("spatial", Column::Bool(cols.2))
            .with("confidence", Column::F64(cols.3))
            .with("animal_strategy", Column::Str(cols.4))
            .with_meta("arena", "circle")
            .with_meta("missing.policy", policy)
            .with_meta("missing.dropped", repairs.dropped.to_string())
            .with_meta("missing.interpolated", repairs.interpolated.to_string())
            .with_meta("missing.untimed", repairs.untimed.to_string())
            .with_meta("missing.outside", repairs.outside.to_string())
            .with_meta("missing.tracks", repairs.tracks.to_string());
        written(table.write_parquet(&target))?;
    }
    if repairs != Repairs::default() {
        eprintln!(
            "note: {origin}: --missing {policy}: {} samples without a position dropped, {} \
             interpolated, {} with a missing or repeated time dropped, in {} of {n} tracks{}",
            repairs.dropped,
            repairs.interpolated,
            repairs.untimed,
            repairs.tracks,
            if repairs.outside > 0 {
                format!(
                    " ({} of them lay beyond twice the radius from the pool centre)",
                    repairs.outside
                )
            } else {
                String::new()
            }
        );
    }
    if !too_short.is_empty() {
        eprintln!(
            "note: {origin}: fewer than 2 samples left in episode(s) {}: called unknown",
            too_short.join(", ")
        );
    }
    let summary: Vec<String> = counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!("{n} tracks: {}", summary.join(", "));
    Ok(ExitCode::SUCCESS)
}
