//! `mwm-pipe tool …`: replays of updates and rollouts recorded from the reference training code;
//! labelling samples and strategy classification of trajectory tables.

use anyhow::{Context, Result};
use mwm_pipe::agent::replay::{replay_rollouts, replay_updates, TOLERANCE};
use mwm_pipe::agent::BackendKind;
use mwm_pipe::analysis::activations::{
    read_activations, score_table_units, MapColumns, ScoreColumns,
};
use mwm_pipe::analysis::animal::{classify_timed_track, AnimalStrategy, Pool};
use mwm_pipe::analysis::classify::{confusion, Confusion, LabelledSet};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::images::{contact_sheet, trajectory_image, Image};
use mwm_pipe::analysis::labels;
use mwm_pipe::analysis::model::{cross_validate, evaluate, group_folds, Grouping, Method, Model};
use mwm_pipe::analysis::representation::{MapNames, MapOptions};
use mwm_pipe::analysis::strategy::{features, Rules, Strategy, FEATURE_NAMES};
use mwm_pipe::analysis::trajectory::{read_episodes, read_tracks, Missing, Repairs, Schema};
use mwm_pipe::maze::Revision;
use mwm_pipe::table::{write_atomic, Column, Table};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

fn read_json(file: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", file.display()))
}

fn exit(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// How a path resolves for comparison: canonical if it exists, else its canonical folder plus its
/// name (an output usually does not exist yet), else as given.
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether `a` and `b` are one existing file: same device and inode, so a symlink, a `..` detour
/// or a hard link to the input all count.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses, before anything is read or written, an output (`(flag, path)`) that is one of the
/// inputs or another output. The tools write by renaming a finished file over the target, so
/// `--out` naming the input would replace the data being analysed with its analysis and exit 0.
fn refuse_overwrites(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<()> {
    for (k, &(flag, out)) in outputs.iter().enumerate() {
        if let Some((in_flag, input)) = inputs.iter().find(|(_, i)| same_file(out, i)) {
            anyhow::bail!(
                "{flag} {} is the input {in_flag} {} (both are {}): refusing to overwrite an \
                 input; nothing was written",
                out.display(),
                input.display(),
                resolved(input).display()
            );
        }
        let out_at = resolved(out);
        if let Some((other_flag, other)) = outputs[..k]
            .iter()
            .find(|(_, o)| same_file(out, o) || resolved(o) == out_at)
        {
            anyhow::bail!(
                "{flag} {} and {other_flag} {} are the same file ({}): one would overwrite the \
                 other; nothing was written",
                out.display(),
                other.display(),
                out_at.display()
            );
        }
    }
    Ok(())
}

pub fn replay_update(files: &[impl AsRef<Path>], backend: BackendKind) -> Result<ExitCode> {
    // Before any file is read: the build, not a file, is what lacks the backend.
    backend.available()?;
    let (mut k, mut dw, mut dadam, mut dloss, mut ok) = (0usize, 0.0f64, 0.0f64, 0.0f64, true);
    for file in files {
        let file = file.as_ref();
        let doc = read_json(file)?;
        let replays =
            replay_updates(&doc, backend).with_context(|| format!("{}", file.display()))?;
        for r in replays {
            println!(
                "{} update {:>4}: |Δw| {:.2e}  |Δ adam| {:.2e}  |Δ loss| {:.2e} ({})  |Δ returns| {:.2e}  |Δ forward| {:.2e}  {}",
                file.display(),
                r.update_index,
                r.max_dw,
                r.max_dadam,
                r.max_dloss,
                r.worst_loss,
                r.max_dreturns,
                r.max_dforward,
                if r.ok() { "ok" } else { "MISMATCH" }
            );
            k += 1;
            dw = dw.max(r.max_dw);
            dadam = dadam.max(r.max_dadam);
            dloss = dloss.max(r.max_dloss);
            ok &= r.ok();
        }
    }
    println!("replayed {k} updates, max |Δw| = {dw:.3e}, max |Δ adam| = {dadam:.3e}, max |Δ loss| = {dloss:.3e} (tolerance {TOLERANCE:e} on weights)");
    Ok(exit(ok))
}

pub fn replay_rollout(
    files: &[impl AsRef<Path>],
    revision: Revision,
    backend: BackendKind,
) -> Result<ExitCode> {
    backend.available()?;
    let mut k = 0usize;
    let mut worst = [0.0f64; 5];
    let mut ok = true;
    for file in files {
        let file = file.as_ref();
        let doc = read_json(file)?;
        let replays = replay_rollouts(&doc, revision, backend)
            .with_context(|| format!("{}", file.display()))?;
        for r in replays {
            println!(
                "{} rollout {:>4}: |Δobs| {:.2e}  |Δreward| {:.2e}  |Δvalue| {:.2e}  |Δlogp| {:.2e}  |Δh| {:.2e}  mask mismatches {}  {}",
                file.display(),
                r.update_index,
                r.max_dobs,
                r.max_dreward,
                r.max_dvalue,
                r.max_dlogp,
                r.max_dh,
                r.mask_mismatches,
                if r.ok() { "ok" } else { "MISMATCH" }
            );
            k += 1;
            for (w, d) in worst.iter_mut().zip([
                r.max_dobs,
                r.max_dreward,
                r.max_dvalue,
                r.max_dlogp,
                r.max_dh,
            ]) {
                *w = w.max(d);
            }
            ok &= r.ok();
        }
    }
    let [o, rw, v, l, h] = worst;
    println!("replayed {k} rollouts, max |Δobs| = {o:.3e}, max |Δreward| = {rw:.3e}, max |Δvalue| = {v:.3e}, max |Δlogp| = {l:.3e}, max |Δh| = {h:.3e} (tolerance {TOLERANCE:e})");
    Ok(exit(ok))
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

/// `tool label-sheets`: a labelling sample, its contact sheets and a labels template.
pub fn label_sheets(
    files: &[PathBuf],
    n: usize,
    seed: u64,
    per_sheet: usize,
    candidates: Option<Strategy>,
    exclude: &[PathBuf],
    out: &Path,
) -> Result<ExitCode> {
    // The one file of the sample that could replace an input: the contact sheets are PNG (no
    // Parquet input can be one) and an existing labels.csv is kept.
    let sample_path = out.join("episodes.parquet");
    let inputs: Vec<(&str, &Path)> = files
        .iter()
        .map(|f| ("--trajectories", f.as_path()))
        .chain(exclude.iter().map(|f| ("--exclude", f.as_path())))
        .collect();
    refuse_overwrites(&inputs, &[("--out", &sample_path)])?;
    let mut tables = Vec::new();
    for f in files {
        let t = Table::read_parquet(f)?;
        tables.push((source_name(f, &t), t));
    }
    // Episodes already drawn into earlier samples: (source, update, source episode).
    let mut drawn: Vec<(String, u64, i64)> = Vec::new();
    for f in exclude {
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
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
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
        let path = out.join(format!("sheet-{k:02}.png"));
        write_atomic(&path, &sheet.png())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    sample.write_parquet(&sample_path)?;
    let labels_path = out.join("labels.csv");
    if labels_path.exists() {
        println!("kept the existing {}", labels_path.display());
    } else {
        write_atomic(&labels_path, csv.as_bytes())?;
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

/// `tool classify`: one row per episode (episode, class, spatial, confidence); with `labels`, the
/// accuracy and confusion matrix against them.
pub fn classify(
    trajectories: &Path,
    out: Option<&Path>,
    method: Method,
    labels_csv: Option<&Path>,
    features_out: Option<&Path>,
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
    let origin = trajectories.display().to_string();
    let table = Table::read_parquet(trajectories)?;
    let episodes = read_episodes(&table, None, Schema::Agent, &origin)?;
    let model = shipped_model(method)?;
    let labelled = model.classify(&episodes);
    if let Some(path) = labels_csv {
        let truth = labels::read_labels(path)?;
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
        t.write_parquet(path)?;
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
        result.write_parquet(out)?;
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

/// `tool strategy-eval`: each method scored on episodes it was not fitted on — the held-out third
/// of the hash split (`group` None), or leave-one-group-out folds over agents or conditions.
pub fn strategy_eval(
    dir: Option<&Path>,
    errors: bool,
    group: Option<Grouping>,
    json: bool,
) -> Result<ExitCode> {
    let set = match dir {
        Some(d) => LabelledSet::read(d)?,
        None => LabelledSet::shipped()?,
    };
    match group {
        None => hash_eval(&set, errors, json),
        Some(g) => grouped_eval(&set, errors, g, json),
    }
}

fn hash_eval(set: &LabelledSet, errors: bool, json: bool) -> Result<ExitCode> {
    let held = set.held_out.iter().filter(|h| **h).count();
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

/// `tool label-merge`: labelled samples (folders with episodes.parquet and a labels CSV) into one.
pub fn label_merge(samples: &[PathBuf], labels_name: &str, out: &Path) -> Result<ExitCode> {
    let inputs: Vec<(PathBuf, PathBuf)> = samples
        .iter()
        .map(|d| (d.join("episodes.parquet"), d.join(labels_name)))
        .collect();
    let named: Vec<(&str, &Path)> = inputs
        .iter()
        .flat_map(|(e, l)| [("sample", e.as_path()), ("sample", l.as_path())])
        .collect();
    let (episodes_out, labels_out) = (out.join("episodes.parquet"), out.join("labels.csv"));
    refuse_overwrites(&named, &[("--out", &episodes_out), ("--out", &labels_out)])?;
    let mut parts = Vec::new();
    for dir in samples {
        let t = Table::read_parquet(&dir.join("episodes.parquet"))?;
        let l = labels::read_labels(&dir.join(labels_name))?;
        parts.push((t, l));
    }
    let (table, rows) = labels::merge(&parts)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    table.write_parquet(&episodes_out)?;
    write_atomic(&labels_out, labels::labels_csv(&rows).as_bytes())?;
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

/// The round pool of `--arena circle`.
pub struct PoolArgs {
    pub center: [f64; 2],
    pub radius: f64,
    pub platform: [f64; 3],
}

/// `tool classify --arena circle`: animal tracks (episode, t, x, y, optionally time) into the
/// animal-research vocabulary, mapped onto the paper's classes (docs/animal_tracks.md). Missing
/// samples are handled by `missing` and counted in a note and in the output's metadata; a track
/// left with fewer than 2 samples is `unknown`.
pub fn classify_animal(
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
    let (tracks, repairs) = read_tracks(&table, &origin, missing)?;
    let [px, py, pr] = pool.platform;
    let pool = Pool::new(pool.center, pool.radius, [px, py], pr)
        .context("--center/--radius/--platform")?;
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
        Table::new("strategies")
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
            .with_meta("missing.tracks", repairs.tracks.to_string())
            .write_parquet(out)?;
    }
    if repairs != Repairs::default() {
        eprintln!(
            "note: {origin}: --missing {policy}: {} samples without a position dropped, {} \
             interpolated, {} with a missing or repeated time dropped, in {} of {n} tracks",
            repairs.dropped, repairs.interpolated, repairs.untimed, repairs.tracks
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

/// `tool score`: every unit of a long-format activation table, pooled (docs/representation.md).
/// Nothing is written unless every unit scores.
pub fn score(
    activations: &Path,
    out: &Path,
    maps: Option<&Path>,
    names: &MapNames,
) -> Result<ExitCode> {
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
        meta(map_cols.into_table()).write_parquet(path)?;
    }
    meta(scores.into_table()).write_parquet(out)?;
    println!(
        "scored {} units ({} steps) into {}",
        scored.len(),
        steps,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
