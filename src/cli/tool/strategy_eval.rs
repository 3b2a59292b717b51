//! `mwm-pipe tool strategy-eval`.

use super::animal::{self, PoolArgs, WordArgs};
use anyhow::Result;
use mwm_pipe::analysis::classify::{Confusion, LabelledSet};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::{cross_validate, evaluate, group_folds, Grouping};
use mwm_pipe::analysis::strategy::Strategy;
use mwm_pipe::readers::read_labelled_set;
use std::path::PathBuf;
use std::process::ExitCode;

/// Fit each strategy classifier on the labelled set's training part and score it on the
/// held-out third: 5-class and spatial accuracy, confusion matrix. With --arena circle: animal
/// tracks and their hand labels, leave-one-animal-out.
#[derive(clap::Args)]
pub struct Args {
    /// A labelled set folder (episodes.parquet, labels.csv); default: the shipped one. Circle: a
    /// labels CSV of the --trajectories' tracks (episode, a tag column, an animal column).
    #[arg(long)]
    labels: Option<PathBuf>,
    /// square (the labelled agent episodes) or circle (animal tracks: --trajectories, --labels,
    /// the pool; docs/animal_tracks.md).
    #[arg(long, default_value = "square", value_parser = ["square", "circle"])]
    arena: String,
    /// Animal tracks (circle): columns episode, t, x, y, optionally time.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    #[command(flatten)]
    pool: PoolArgs,
    #[command(flatten)]
    words: WordArgs,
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
}

/// `tool strategy-eval`: each method scored on episodes it was not fitted on — the held-out third
/// of the hash split (`group` None), or leave-one-group-out folds over agents or conditions.
pub fn run(args: Args) -> Result<ExitCode> {
    if args.arena == "circle" {
        let (Some(trajectories), Some(labels)) = (&args.trajectories, &args.labels) else {
            anyhow::bail!(
                "--arena circle needs --trajectories TRACKS.parquet and --labels LABELS.csv (and \
                 --center, --radius, --platform)"
            );
        };
        return animal::evaluate(
            trajectories,
            labels,
            &args.pool,
            &args.words,
            args.errors,
            args.json,
        );
    }
    let Args {
        labels,
        errors,
        group,
        json,
        ..
    } = args;
    let group = match group.as_str() {
        "agent" => Some(Grouping::Agent),
        "condition" => Some(Grouping::Condition),
        _ => None,
    };
    let set = match labels.as_deref() {
        Some(d) => read_labelled_set(d)?,
        None => LabelledSet::shipped()?,
    };
    match group {
        None => hash_eval(&set, errors, json),
        Some(g) => grouped_eval(&set, errors, g, json),
    }
}

fn hash_eval(set: &LabelledSet, errors: bool, json: bool) -> Result<ExitCode> {
    let held = set.held_out.iter().filter(|h| **h).count();
    if held == 0 || held == set.held_out.len() {
        anyhow::bail!(
            "the labelled set has {} labelled episodes: {} to fit on and {held} held out (a third, \
             by hash); scoring needs at least one of each: label more episodes",
            set.held_out.len(),
            set.held_out.len() - held
        );
    }
    let evals = evaluate(set, &ForestParams::default())?;
    if json {
        let methods: Vec<serde_json::Value> = evals
            .iter()
            .map(|e| {
                let mut v = serde_json::json!({
                    "method": e.method.name(),
                    "held_out": confusion_json(&e.held_out),
                    "held_out_clear": confusion_json(&e.held_out_clear),
                    "training": confusion_json(&e.training),
                });
                if errors {
                    v["errors"] = errors_json(set, e.errors.iter().map(|&(k, p)| (k, p, None)));
                }
                v
            })
            .collect();
        let v = serde_json::json!({
            "labelled_episodes": set.episodes.len(),
            "split": "hash",
            "methods": methods,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{} labelled episodes: {} for fitting, {} held out (a third, by hash of source, update and episode)",
        set.episodes.len(),
        set.episodes.len() - held,
        held
    );
    for e in &evals {
        println!(
            "\n{}: held-out 5-class accuracy {:.1} %, spatial vs non-spatial {:.1} % (on the fitting part: {:.1} %, {:.1} %)",
            e.method.name(),
            100.0 * e.held_out.accuracy(),
            100.0 * e.held_out.spatial_accuracy(),
            100.0 * e.training.accuracy(),
            100.0 * e.training.spatial_accuracy()
        );
        print!("{}", e.held_out.render());
        println!("  recall: {}", recalls(&e.held_out));
        println!(
            "  on the {} held-out episodes whose label is not marked ambiguous: {:.1} %, {:.1} %",
            e.held_out_clear.total(),
            100.0 * e.held_out_clear.accuracy(),
            100.0 * e.held_out_clear.spatial_accuracy()
        );
        if errors {
            for &(k, p) in &e.errors {
                println!("  {}", error_line(set, k, p));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// An episode a method got wrong, as one line.
fn error_line(set: &LabelledSet, k: usize, predicted: Strategy) -> String {
    format!(
        "episode {:>4} ({}): labelled {}, predicted {}{}",
        set.episodes[k].episode,
        set.sources[k],
        set.labels[k].label(),
        predicted.label(),
        if set.ambiguous[k] {
            " (label marked ambiguous)"
        } else {
            ""
        }
    )
}

/// Wrong predictions (index into the set, predicted, fold) for `--json --errors`.
fn errors_json<'a>(
    set: &LabelledSet,
    wrong: impl Iterator<Item = (usize, Strategy, Option<&'a str>)>,
) -> serde_json::Value {
    wrong
        .map(|(k, p, fold)| {
            let mut v = serde_json::json!({
                "episode": set.episodes[k].episode,
                "source": set.sources[k],
                "label": set.labels[k].label(),
                "predicted": p.label(),
                "ambiguous": set.ambiguous[k],
            });
            if let Some(f) = fold {
                v["fold"] = serde_json::json!(f);
            }
            v
        })
        .collect()
}

/// Mean, sample SD and minimum of per-fold values.
fn fold_summary(v: &[f64]) -> (f64, f64, f64) {
    (
        mwm_pipe::analysis::stats::mean(v),
        mwm_pipe::analysis::stats::sample_sd(v),
        v.iter().copied().fold(f64::INFINITY, f64::min),
    )
}

fn grouped_eval(set: &LabelledSet, errors: bool, g: Grouping, json: bool) -> Result<ExitCode> {
    let groups: Vec<String> = set.sources.iter().map(|s| g.key(s)).collect();
    let n_groups = group_folds(&groups).len();
    if n_groups < 2 {
        anyhow::bail!(
            "--group {}: the labelled set holds {n_groups} {}(s); holding one out needs at least two",
            g.name(),
            g.name()
        );
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cvs = cross_validate(set, &groups, &ForestParams::default(), threads)?;
    let all = |_: usize| true;
    let clear = |k: usize| !set.ambiguous[k];
    let mut methods = Vec::new();
    if !json {
        println!(
            "{} labelled episodes of {n_groups} {}s: leave-one-{}-out cross-validation, {n_groups} folds (each method fitted on the other {}s' episodes, scored on the held-out one's)",
            set.episodes.len(),
            g.name(),
            g.name(),
            g.name()
        );
    }
    for cv in &cvs {
        let per_fold: Vec<Confusion> = cv
            .folds
            .iter()
            .map(|f| f.confusion(&set.labels, all))
            .collect();
        let acc: Vec<f64> = per_fold.iter().map(Confusion::accuracy).collect();
        let sacc: Vec<f64> = per_fold.iter().map(Confusion::spatial_accuracy).collect();
        let (pooled, pooled_clear) = (cv.pooled(&set.labels, all), cv.pooled(&set.labels, clear));
        let wrong = cv.folds.iter().flat_map(|f| {
            f.predictions
                .iter()
                .filter(|&&(k, p)| set.labels[k] != p)
                .map(|&(k, p)| (k, p, Some(f.group.as_str())))
        });
        let ((am, asd, amin), (sm, ssd, smin)) = (fold_summary(&acc), fold_summary(&sacc));
        if json {
            let folds: Vec<serde_json::Value> = cv
                .folds
                .iter()
                .zip(&per_fold)
                .map(|(f, c)| {
                    let mut v = confusion_json(c);
                    v["held_out"] = serde_json::json!(f.group);
                    v
                })
                .collect();
            let summary =
                |m: f64, sd: f64, min: f64| serde_json::json!({"mean": m, "sd": sd, "min": min});
            let mut v = serde_json::json!({
                "method": cv.method.name(),
                "folds": folds,
                "fold_accuracy": summary(am, asd, amin),
                "fold_spatial_accuracy": summary(sm, ssd, smin),
                "pooled": confusion_json(&pooled),
                "pooled_clear": confusion_json(&pooled_clear),
            });
            if errors {
                v["errors"] = errors_json(set, wrong);
            }
            methods.push(v);
            continue;
        }
        println!("\n{}:", cv.method.name());
        println!(
            "  {:<44} {:>8} {:>8} {:>8}",
            format!("held-out {}", g.name()),
            "episodes",
            "5-class",
            "spatial"
        );
        for ((f, c), (a, s)) in cv.folds.iter().zip(&per_fold).zip(acc.iter().zip(&sacc)) {
            println!(
                "  {:<44} {:>8} {:>6.1} % {:>6.1} %",
                f.group,
                c.total(),
                100.0 * a,
                100.0 * s
            );
        }
        let worst = |v: &[f64]| {
            cv.folds
                .iter()
                .zip(v)
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map_or("", |(f, _)| f.group.as_str())
                .to_string()
        };
        println!(
            "  over the {n_groups} folds: 5-class {:.1} ± {:.1} % (mean ± SD), min {:.1} % ({}); spatial {:.1} ± {:.1} %, min {:.1} % ({})",
            100.0 * am,
            100.0 * asd,
            100.0 * amin,
            worst(&acc),
            100.0 * sm,
            100.0 * ssd,
            100.0 * smin,
            worst(&sacc)
        );
        println!(
            "  pooled over folds ({} episodes, each held out once): 5-class {:.1} %, spatial {:.1} %; labels not marked ambiguous ({}): {:.1} %, {:.1} %",
            pooled.total(),
            100.0 * pooled.accuracy(),
            100.0 * pooled.spatial_accuracy(),
            pooled_clear.total(),
            100.0 * pooled_clear.accuracy(),
            100.0 * pooled_clear.spatial_accuracy()
        );
        println!("  pooled recall: {}", recalls(&pooled));
        print!("{}", pooled.render());
        print!("{}", render_spatial(&pooled));
        if errors {
            for (k, p, fold) in wrong {
                println!("  {} [fold {}]", error_line(set, k, p), fold.unwrap_or(""));
            }
        }
    }
    if json {
        let v = serde_json::json!({
            "labelled_episodes": set.episodes.len(),
            "split": g.name(),
            "folds": n_groups,
            "methods": methods,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    Ok(ExitCode::SUCCESS)
}

/// A confusion matrix with the accuracies and per-class recalls read from it, for `--json`.
fn confusion_json(c: &Confusion) -> serde_json::Value {
    let recall: serde_json::Map<String, serde_json::Value> = Strategy::ALL
        .iter()
        .map(|&s| (s.label().to_string(), serde_json::json!(c.recall(s))))
        .collect();
    serde_json::json!({
        "episodes": c.total(),
        "accuracy": c.accuracy(),
        "spatial_accuracy": c.spatial_accuracy(),
        "recall": recall,
        "confusion": c.counts,
        "spatial_confusion": c.spatial(),
    })
}

/// One line of per-class recalls: `direct 52/55 (94.5 %), …`.
fn recalls(c: &Confusion) -> String {
    Strategy::ALL
        .iter()
        .map(|&s| {
            let row: usize = c.counts[s.index()].iter().sum();
            format!(
                "{} {}/{row} ({:.1} %)",
                s.display(),
                c.counts[s.index()][s.index()],
                100.0 * c.recall(s)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The spatial / non-spatial 2×2 matrix as plain text (rows = truth).
fn render_spatial(c: &Confusion) -> String {
    let m = c.spatial();
    format!(
        "{:>12} | {:>8} {:>11}\n{:>12} | {:>8} {:>11}\n{:>12} | {:>8} {:>11}\n",
        "truth \\ →",
        "spatial",
        "non-spatial",
        "spatial",
        m[0][0],
        m[0][1],
        "non-spatial",
        m[1][0],
        m[1][1]
    )
}
