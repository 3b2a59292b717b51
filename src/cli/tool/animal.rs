//! `--arena circle` of `tool classify` and `tool strategy-eval`: animal tracks called by the
//! shipped rules (in Garthe / Rtrack's words or in Gehring's), or by a forest fitted on a lab's own
//! labelled tracks; that forest's and the rules' leave-animals-out scores (docs/animal_tracks.md).

use super::refuse_overwrites;
use crate::cli::output::{output_file, written};
use anyhow::{Context, Result};
use mwm_pipe::analysis::animal::{
    classify_timed_track, AnimalLabel, AnimalStrategy, Pool, TrackFeatures,
};
use mwm_pipe::analysis::animal_model::{
    garthe_in_gehring, leave_animals_out, parse_track_labels, score, LabelsSpec, Learner, Matrix,
    Row, RuleList, Scores, TrackForest, TrackLabel, TrackLabels, Vocabulary,
};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::Method;
use mwm_pipe::analysis::trajectory::{read_tracks, Missing, Reach, Repairs};
use mwm_pipe::table::{Column, Table};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;

/// The round pool (`--arena circle`).
#[derive(clap::Args)]
pub struct PoolArgs {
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
    missing: Missing,
}

/// The words of the calls and of a labels file (`--arena circle`).
#[derive(clap::Args)]
pub struct WordArgs {
    /// Vocabulary (circle): garthe (Garthe et al. 2009 / Rtrack; the default without --labels),
    /// gehring (Gehring et al. 2015: TT IC SC ST SO DF), or own (a labels file's own tags; the
    /// default with --labels).
    #[arg(long)]
    vocabulary: Option<String>,
    /// The spatial classes, comma-separated (circle, with --labels): every other class is
    /// non-spatial. Overrides a shipped vocabulary's mapping; in a file's own words, the only way
    /// to get a spatial level.
    #[arg(long, value_delimiter = ',')]
    spatial: Option<Vec<String>>,
    /// The labels file's tag column (circle; default: labels, label, class or strategy).
    #[arg(long)]
    label_column: Option<String>,
    /// The labels file's animal column (circle; default: animal, rat, mouse, subject, id or
    /// rat_id). strategy-eval holds out one animal at a time.
    #[arg(long)]
    animal_column: Option<String>,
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

/// The tracks of a table, each called by the Garthe rules (`None`: fewer than 2 samples left).
struct Tracks {
    origin: String,
    episodes: Vec<i64>,
    calls: Vec<Option<AnimalLabel>>,
    repairs: Repairs,
    missing: Missing,
}

impl Tracks {
    /// Reads and calls every track, printing what was repaired and which tracks are too short.
    fn read(trajectories: &Path, pool: &PoolArgs) -> Result<Tracks> {
        let (Some(center), Some(radius), Some([px, py, pr])) =
            (pool.center, pool.radius, pool.platform)
        else {
            anyhow::bail!("--arena circle needs --center X,Y, --radius R and --platform X,Y,R");
        };
        let origin = trajectories.display().to_string();
        let table = Table::read_parquet(trajectories)?;
        let pool_geometry =
            Pool::new(center, radius, [px, py], pr).context("--center/--radius/--platform")?;
        // A position beyond twice the radius from the centre is not the animal in the pool.
        let reach = Reach {
            centre: center,
            max: 2.0 * radius,
        };
        let (tracks, repairs) = read_tracks(&table, &origin, pool.missing, Some(reach))?;
        let mut out = Tracks {
            origin,
            episodes: Vec::new(),
            calls: Vec::new(),
            repairs,
            missing: pool.missing,
        };
        let mut too_short = Vec::new();
        for track in &tracks {
            let poses: Vec<[f64; 2]> = track
                .x
                .iter()
                .zip(&track.y)
                .map(|(&x, &y)| [x, y])
                .collect();
            let call = if poses.len() < 2 {
                too_short.push(track.episode.to_string());
                None
            } else {
                Some(
                    classify_timed_track(&pool_geometry, &poses, track.time.as_deref())
                        .with_context(|| format!("{}: episode {}", out.origin, track.episode))?,
                )
            };
            out.episodes.push(track.episode);
            out.calls.push(call);
        }
        out.notes(&too_short);
        Ok(out)
    }

    fn notes(&self, too_short: &[String]) {
        let (origin, repairs, n) = (&self.origin, &self.repairs, self.episodes.len());
        if *repairs != Repairs::default() {
            eprintln!(
                "note: {origin}: --missing {}: {} samples without a position dropped, {} \
                 interpolated, {} with a missing or repeated time dropped, in {} of {n} tracks{}",
                self.missing.name(),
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
    }

    /// The feature rows of the labelled tracks, in the labels' order; a labelled episode without a
    /// usable track is refused, naming the labels file's line.
    fn labelled_rows(&self, labels: &TrackLabels, labels_origin: &str) -> Result<Vec<Row>> {
        let at: BTreeMap<i64, usize> = self
            .episodes
            .iter()
            .enumerate()
            .map(|(k, &e)| (e, k))
            .collect();
        labels
            .rows
            .iter()
            .map(|l| {
                let k = at.get(&l.episode).with_context(|| {
                    format!(
                        "{labels_origin}: line {}: episode {} has no track in {}",
                        l.line, l.episode, self.origin
                    )
                })?;
                let call = self.calls[*k].as_ref().with_context(|| {
                    format!(
                        "{labels_origin}: line {}: episode {}: fewer than 2 samples left in {}, \
                         nothing to learn from",
                        l.line, l.episode, self.origin
                    )
                })?;
                Ok(call.features.values())
            })
            .collect()
    }

    /// The metadata every output table of circle tracks carries.
    fn meta(&self, table: Table) -> Table {
        let r = &self.repairs;
        table
            .with_meta("arena", "circle")
            .with_meta("missing.policy", self.missing.name())
            .with_meta("missing.dropped", r.dropped.to_string())
            .with_meta("missing.interpolated", r.interpolated.to_string())
            .with_meta("missing.untimed", r.untimed.to_string())
            .with_meta("missing.outside", r.outside.to_string())
            .with_meta("missing.tracks", r.tracks.to_string())
    }
}

/// The labels file read as `words` say.
fn read_labels(path: &Path, words: &WordArgs) -> Result<TrackLabels> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{origin}: cannot read"))?;
    let vocabulary = match words.vocabulary.as_deref() {
        None | Some("own") => None,
        Some(v) => Some(vocabulary(v)?),
    };
    let spec = LabelsSpec {
        tag_column: words.label_column.clone(),
        animal_column: words.animal_column.clone(),
        vocabulary,
        spatial: words.spatial.clone(),
    };
    let labels = parse_track_labels(&text, &origin, &spec)?;
    if labels.vocabulary.name == "own" && !labels.vocabulary.has_mapping() {
        if let Some(v) = Vocabulary::SHIPPED.iter().find(|v| {
            Vocabulary::shipped(v).is_some_and(|voc| {
                labels
                    .vocabulary
                    .classes
                    .iter()
                    .all(|c| voc.index(&c.code).is_some())
            })
        }) {
            eprintln!(
                "note: {origin}: every tag is a word of the {v} vocabulary; --vocabulary {v} maps \
                 them onto spatial / non-spatial (without it, or --spatial, there is no spatial \
                 level)"
            );
        }
    }
    Ok(labels)
}

fn vocabulary(name: &str) -> Result<Vocabulary> {
    Vocabulary::shipped(name).with_context(|| {
        format!(
            "--vocabulary {name}: expected {} or own",
            Vocabulary::SHIPPED.join(", ")
        )
    })
}

/// `tool classify --arena circle`: every track called by the Garthe rules (the default), the
/// calibrated Gehring rules (`--vocabulary gehring`), or a classifier fitted on `labels`.
#[allow(clippy::too_many_arguments)]
pub fn classify(
    trajectories: &Path,
    out: Option<&Path>,
    features_out: Option<&Path>,
    labels_csv: Option<&Path>,
    method: Option<Method>,
    pool: &PoolArgs,
    words: &WordArgs,
) -> Result<ExitCode> {
    let inputs: Vec<(&str, &Path)> = std::iter::once(("--trajectories", trajectories))
        .chain(labels_csv.map(|l| ("--labels", l)))
        .collect();
    let outputs: Vec<(&str, &Path)> = out
        .map(|o| ("--out", o))
        .into_iter()
        .chain(features_out.map(|f| ("--features", f)))
        .collect();
    refuse_overwrites(&inputs, &outputs)?;
    // What is at each output path is checked before any input is read (src/cli/output.rs).
    let out = out.map(|o| output_file("--out", o)).transpose()?;
    let features_out = features_out
        .map(|f| output_file("--features", f))
        .transpose()?;
    let tracks = Tracks::read(trajectories, pool)?;
    let result = match labels_csv {
        Some(path) => learnt_calls(&tracks, path, method.unwrap_or(Method::Forest), words)?,
        None => shipped_calls(&tracks, method, words)?,
    };
    if let Some(path) = &out {
        written(tracks.meta(result.table).write_parquet(path))?;
    }
    if let Some(path) = &features_out {
        written(tracks.meta(features_table(&tracks)).write_parquet(path))?;
    }
    let summary: Vec<String> = result
        .counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!("{} tracks: {}", tracks.episodes.len(), summary.join(", "));
    Ok(ExitCode::SUCCESS)
}

/// Calls as an output table and their counts per class.
struct Calls {
    table: Table,
    counts: BTreeMap<String, usize>,
}

/// The shipped rules' calls: Garthe's decision list, or the calibrated Gehring one.
fn shipped_calls(tracks: &Tracks, method: Option<Method>, words: &WordArgs) -> Result<Calls> {
    if method == Some(Method::Forest) {
        anyhow::bail!(
            "--arena circle --method forest needs --labels FILE: the forest is fitted on your own \
             labelled tracks (the shipped classifiers of animal tracks are rules)"
        );
    }
    if words.spatial.is_some() {
        anyhow::bail!("--spatial maps the classes of a labels file: it needs --labels FILE");
    }
    let voc = vocabulary(words.vocabulary.as_deref().unwrap_or("garthe"))?;
    let rules = RuleList::gehring();
    let mut cols = (vec![], vec![], vec![], vec![], vec![]);
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for (&episode, call) in tracks.episodes.iter().zip(&tracks.calls) {
        let (strategy, class, spatial, confidence) = match (call, voc.name.as_str()) {
            (None, _) => {
                let u = AnimalStrategy::Unknown;
                (u.name().to_string(), u.paper_class(), false, 0.0)
            }
            (Some(l), "garthe") => (
                l.strategy.name().to_string(),
                l.paper_class,
                l.spatial,
                l.confidence,
            ),
            (Some(l), _) => {
                let k = rules
                    .classify(&l.features.values(), &voc)
                    .context("the Gehring rules name a class outside Gehring's vocabulary")?;
                (
                    voc.classes[k].code.clone(),
                    voc.paper_class(k).unwrap_or("unknown"),
                    voc.classes[k].spatial == Some(true),
                    f64::NAN,
                )
            }
        };
        *counts.entry(strategy.clone()).or_default() += 1;
        cols.0.push(episode);
        cols.1.push(class.to_string());
        cols.2.push(spatial);
        cols.3.push(confidence);
        cols.4.push(strategy);
    }
    let mut table = Table::new("strategies")
        .with("episode", Column::I64(cols.0))
        .with("class", Column::Str(cols.1))
        .with("spatial", Column::Bool(cols.2));
    // The Garthe rules' confidence (docs/animal_tracks.md); the tuned Gehring rules have none.
    if voc.name == "garthe" {
        table = table.with("confidence", Column::F64(cols.3));
    }
    let table = table
        .with("animal_strategy", Column::Str(cols.4))
        .with_meta("vocabulary", voc.name.clone())
        .with_meta("method", "rules");
    Ok(Calls { table, counts })
}

/// A classifier fitted on the labelled tracks calls every track in the labels' vocabulary.
fn learnt_calls(
    tracks: &Tracks,
    labels_csv: &Path,
    method: Method,
    words: &WordArgs,
) -> Result<Calls> {
    let labels_origin = labels_csv.display().to_string();
    let labels = read_labels(labels_csv, words)?;
    let rows = tracks.labelled_rows(&labels, &labels_origin)?;
    let voc = &labels.vocabulary;
    let all_rows: Vec<Option<Row>> = tracks
        .calls
        .iter()
        .map(|c| c.as_ref().map(|l| l.features.values()))
        .collect();
    let present: Vec<Row> = all_rows.iter().flatten().copied().collect();
    let predicted: Vec<(Option<usize>, Option<f64>)> = match method {
        Method::Forest => {
            let forest = TrackForest::fit(&rows, &labels.rows, voc, &ForestParams::default())?;
            forest
                .predict(&present)
                .into_iter()
                .map(|(k, p)| (Some(k), Some(p)))
                .collect()
        }
        Method::Rules => {
            let rules = gehring_rules_for(voc)?.tune(&rows, &labels.rows, voc);
            present
                .iter()
                .map(|r| (rules.classify(r, voc), None))
                .collect()
        }
    };
    let mut predicted = predicted.into_iter();
    let mut cols = (vec![], vec![], vec![], vec![], vec![]);
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for (&episode, row) in tracks.episodes.iter().zip(&all_rows) {
        let (k, confidence) = match row {
            Some(_) => predicted.next().unwrap_or((None, None)),
            None => (None, Some(0.0)),
        };
        let code = k.map_or("unknown".to_string(), |k| voc.classes[k].code.clone());
        *counts.entry(code.clone()).or_default() += 1;
        cols.0.push(episode);
        cols.1.push(code);
        cols.2
            .push(k.and_then(|k| voc.classes[k].spatial).unwrap_or(false));
        cols.3.push(confidence);
        cols.4.push(
            k.and_then(|k| voc.paper_class(k))
                .unwrap_or("unknown")
                .to_string(),
        );
    }
    let mut table = Table::new("strategies")
        .with("episode", Column::I64(cols.0))
        .with("animal_strategy", Column::Str(cols.1));
    if voc.has_mapping() {
        table = table.with("spatial", Column::Bool(cols.2));
    }
    table = table.with("confidence", Column::OptF64(cols.3));
    if voc.paper_class(0).is_some() {
        table = table.with("class", Column::Str(cols.4));
    }
    let fitted = labels.rows.len();
    eprintln!(
        "note: {} fitted on the {fitted} labelled tracks of {labels_origin} ({} vocabulary: {}); \
         `tool strategy-eval --arena circle` scores it on animals it did not see",
        method.name(),
        voc.name,
        voc.codes().join(", ")
    );
    Ok(Calls {
        table: table
            .with_meta("vocabulary", voc.name.clone())
            .with_meta("method", method.name())
            .with_meta("labels", labels_origin)
            .with_meta("labelled_tracks", fitted.to_string()),
        counts,
    })
}

/// The Gehring rule list's starting point, if `voc` has every class it names.
fn gehring_rules_for(voc: &Vocabulary) -> Result<RuleList> {
    let rules = RuleList::gehring_start();
    if let Some(c) = rules.codes().into_iter().find(|c| voc.index(c).is_none()) {
        anyhow::bail!(
            "--method rules tunes the decision list in Gehring's vocabulary, which names {c}: the \
             {} vocabulary ({}) lacks it; use --vocabulary gehring or --method forest",
            voc.name,
            voc.codes().join(", ")
        );
    }
    Ok(rules)
}

/// One row per track with features (episode, then [`TrackFeatures::NAMES`]); a track too short to
/// have features is left out.
fn features_table(tracks: &Tracks) -> Table {
    let with: Vec<(i64, Row)> = tracks
        .episodes
        .iter()
        .zip(&tracks.calls)
        .filter_map(|(&e, c)| c.as_ref().map(|l| (e, l.features.values())))
        .collect();
    let mut t = Table::new("track_features").with(
        "episode",
        Column::I64(with.iter().map(|(e, _)| *e).collect()),
    );
    for (k, name) in TrackFeatures::NAMES.iter().enumerate() {
        t = t.with(name, Column::F64(with.iter().map(|(_, v)| v[k]).collect()));
    }
    t
}

/// One way of calling the labelled tracks, scored.
struct Evaluated {
    name: &'static str,
    /// How the calls were made, for the printout.
    how: String,
    calls: Vec<Option<usize>>,
    scores: Scores,
}

/// `tool strategy-eval --arena circle`: the labelled tracks called by models that never saw their
/// animal (leave-one-animal-out) and by the shipped rules; strategy accuracy, κ and recalls on
/// single-tag tracks, spatial ones on one-sided tracks.
pub fn evaluate(
    trajectories: &Path,
    labels_csv: &Path,
    pool: &PoolArgs,
    words: &WordArgs,
    errors: bool,
    json: bool,
) -> Result<ExitCode> {
    let tracks = Tracks::read(trajectories, pool)?;
    let labels_origin = labels_csv.display().to_string();
    let labels = read_labels(labels_csv, words)?;
    if labels.animal_column.is_none() {
        anyhow::bail!(
            "{labels_origin}: no animal column (one of animal, rat, mouse, subject, id, rat_id, or \
             --animal-column NAME): leave-animals-out needs to know whose track each is"
        );
    }
    let rows = tracks.labelled_rows(&labels, &labels_origin)?;
    let voc = &labels.vocabulary;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let params = ForestParams::default();
    let mut done: Vec<Evaluated> = Vec::new();
    let mut add = |name: &'static str, how: String, calls: Vec<Option<usize>>| {
        let scores = score(&labels.rows, &calls, voc);
        done.push(Evaluated {
            name,
            how,
            calls,
            scores,
        });
    };
    let forest =
        leave_animals_out(&rows, &labels.rows, voc, Learner::Forest, &params, threads)?.calls;
    add(
        "forest",
        "fitted on the other animals' tracks".into(),
        forest,
    );
    let gehring_words = RuleList::gehring_start()
        .codes()
        .iter()
        .all(|c| voc.index(c).is_some());
    if gehring_words {
        let tuned = leave_animals_out(
            &rows,
            &labels.rows,
            voc,
            Learner::GehringRules,
            &params,
            threads,
        )?;
        add(
            "gehring-rules",
            "thresholds tuned on the other animals' tracks".into(),
            tuned.calls,
        );
        if let Some(chosen) = RuleList::median(&tuned.rules) {
            eprintln!(
                "note: the Gehring rules chosen by the {} folds (each threshold the median of the \
                 folds' tuned thresholds; the shipped list is this on Gehring et al.'s sets 1 and \
                 2, rounded): {chosen}",
                tuned.rules.len()
            );
        }
        let start = RuleList::gehring_start();
        add(
            "gehring-rules-start",
            "as reasoned from the words (the tuning's start; nothing fitted)".into(),
            rows.iter().map(|r| start.classify(r, voc)).collect(),
        );
        let shipped = RuleList::gehring();
        add(
            "gehring-rules-shipped",
            "as shipped (the folds' median thresholds on Gehring et al.'s sets 1 and 2: on those \
             tracks not a test, each fold saw all rats but one)"
                .into(),
            rows.iter().map(|r| shipped.classify(r, voc)).collect(),
        );
    }
    let garthe_calls: Vec<AnimalStrategy> = labels
        .rows
        .iter()
        .map(|l| {
            let k = tracks.episodes.iter().position(|&e| e == l.episode);
            k.and_then(|k| tracks.calls[k].as_ref())
                .map_or(AnimalStrategy::Unknown, |c| c.strategy)
        })
        .collect();
    match voc.name.as_str() {
        "garthe" => add(
            "garthe-rules",
            "the shipped decision list (nothing fitted)".into(),
            garthe_calls.iter().map(|s| voc.index(s.name())).collect(),
        ),
        _ if gehring_words => add(
            "garthe-rules",
            "the shipped Garthe / Rtrack decision list, its words put into Gehring's \
             (docs/animal_tracks.md; nothing fitted)"
                .into(),
            garthe_calls
                .iter()
                .map(|&s| garthe_in_gehring(s).and_then(|c| voc.index(c)))
                .collect(),
        ),
        _ => {}
    }
    let animals = {
        let mut a: Vec<&str> = labels
            .rows
            .iter()
            .filter_map(|l| l.animal.as_deref())
            .collect();
        a.sort_unstable();
        a.dedup();
        a.len()
    };
    if json {
        let methods: Vec<serde_json::Value> = done
            .iter()
            .map(|e| {
                let mut v = serde_json::json!({
                    "method": e.name,
                    "how": e.how,
                    "strategy": matrix_json(&e.scores.strategy),
                });
                if let Some(m) = &e.scores.spatial {
                    v["spatial"] = matrix_json(m);
                }
                if errors {
                    v["errors"] = wrong(&labels, e)
                        .map(|(l, call)| {
                            serde_json::json!({
                                "episode": l.episode,
                                "animal": l.animal,
                                "labels": tags(voc, l),
                                "call": call,
                            })
                        })
                        .collect();
                }
                v
            })
            .collect();
        let v = serde_json::json!({
            "labelled_tracks": labels.rows.len(),
            "animals": animals,
            "vocabulary": voc.name,
            "classes": voc.codes(),
            "split": "leave-one-animal-out",
            "methods": methods,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let singles = labels.rows.iter().filter(|l| l.single().is_some()).count();
    let sided = labels.rows.iter().filter(|l| l.side(voc).is_some()).count();
    println!(
        "{} labelled tracks of {animals} animals ({} vocabulary: {}), {singles} with one tag{}; \
         leave-one-animal-out: every fitted model calls only the tracks of an animal it never saw",
        labels.rows.len(),
        voc.name,
        voc.codes().join(", "),
        if voc.has_mapping() {
            format!(", {sided} whose tags lie on one side (spatial or not)")
        } else {
            " (no spatial mapping: --vocabulary or --spatial gives one)".into()
        }
    );
    for e in &done {
        let s = &e.scores.strategy;
        println!(
            "\n{}: {}\n  strategy, {} single-tag tracks: {:.1} % agree, κ {:.2}",
            e.name,
            e.how,
            s.total(),
            100.0 * s.accuracy(),
            s.kappa()
        );
        print!("{}", s.render());
        if let Some(m) = &e.scores.spatial {
            println!(
                "  spatial vs non-spatial, {} one-sided tracks: {:.1} % agree, κ {:.2}",
                m.total(),
                100.0 * m.accuracy(),
                m.kappa()
            );
            print!("{}", m.render());
        }
        if errors {
            for (l, call) in wrong(&labels, e) {
                println!(
                    "  episode {} (animal {}, line {}): labelled {}, called {call}",
                    l.episode,
                    l.animal.as_deref().unwrap_or("?"),
                    l.line,
                    tags(voc, l)
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A track's tags as the file writes them.
fn tags(voc: &Vocabulary, l: &TrackLabel) -> String {
    l.tags
        .iter()
        .map(|&k| voc.classes[k].code.as_str())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The scored tracks a method got wrong (a single-tag track called another class, or a one-sided
/// track called on the other side), with the call.
fn wrong<'a>(
    labels: &'a TrackLabels,
    e: &'a Evaluated,
) -> impl Iterator<Item = (&'a TrackLabel, String)> + 'a {
    let voc = &labels.vocabulary;
    labels.rows.iter().zip(&e.calls).filter_map(move |(l, &c)| {
        let miss_class = l.single().is_some_and(|t| c != Some(t));
        let miss_side = l
            .side(voc)
            .is_some_and(|s| c.and_then(|k| voc.classes[k].spatial) != Some(s));
        (miss_class || miss_side)
            .then(|| (l, c.map_or("none".into(), |k| voc.classes[k].code.clone())))
    })
}

/// A matrix with its accuracy, κ and recalls, for `--json`.
fn matrix_json(m: &Matrix) -> serde_json::Value {
    let recall: serde_json::Map<String, serde_json::Value> = m
        .classes
        .iter()
        .enumerate()
        .filter(|(k, _)| m.recall(*k).1 > 0)
        .map(|(k, c)| {
            let (r, n) = m.recall(k);
            (c.clone(), serde_json::json!(r as f64 / n as f64))
        })
        .collect();
    serde_json::json!({
        "tracks": m.total(),
        "accuracy": m.accuracy(),
        "kappa": m.kappa(),
        "classes": m.classes,
        "confusion": m.counts,
        "recall": recall,
    })
}
