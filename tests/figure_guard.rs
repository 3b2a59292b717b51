//! The figure guard: a tiny study that makes every figure of the report draw, each figure's PNG
//! pinned per (figure id, version) in tests/fixtures/figure_guard.json. A figure whose PNG changes
//! while its `version` stays fails here, naming the figure to bump; a bumped figure needs new pins
//! (`MWM_PIPE_UPDATE_PINS=1 cargo test --release --test figure_guard`). Drawing code shared by
//! several figures (src/report/) is covered too: a change there fails every figure it alters.
//!
//! As in tests/version_guard.rs, exact digests are compared on machines with the CPU features the
//! pins were made with (glibc picks libm variants by CPU feature, which may move a pixel); elsewhere
//! each figure must still be drawn, with its PNG's width and height as pinned.

mod guard;

use guard::Quiet;
use mwm_pipe::pipeline::exec::{self, Dirs, Outcome, RunOptions};
use mwm_pipe::pipeline::spec::load;
use mwm_pipe::pipeline::store::{Meta, Store};
use mwm_pipe::report::figs::FIGURES;
use mwm_pipe::stages::REGISTRY;
use mwm_pipe::table::Table;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Control, a numerical task, a categorical one, FW+QP and a reward task, two seeds each (Fig. 8's
/// box plots and t-tests need two agents a condition), trained past the 20,000 env steps the loss
/// and learning-curve figures skip.
const PIPELINE: &str = "name: figures
matrix:
  seed: [1, 2]
  aux: [none, goal_distance, faced_wall, faced_wall+quadrant_position, explore_bonus]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 25600, variant: 4_wall_colors}
stages:
  train: {kind: train, foreach: [seed, aux], params: {seed: '${seed}', aux: '${aux}'}}
  checkpoints: {kind: checkpoint, foreach: [seed, aux], inputs: [train], params: {updates: [0, 79]}}
  rollouts: {kind: rollout-collect, foreach: [seed, aux], where: {seed: [1]}, inputs: [checkpoints], params: {starts: representation_rim}}
  model: {kind: strategy-model, params: {labels: tests/fixtures/labels-small, trees: 10}}
  strategies: {kind: classify, foreach: [seed, aux], where: {seed: [1]}, inputs: [rollouts, model]}
  representation: {kind: representation-score, foreach: [seed, aux], where: {seed: [1]}, inputs: [checkpoints, strategies]}
  gradients:
    kind: gradient-cosine
    foreach: [seed, aux]
    where: {seed: [1], aux: [goal_distance, explore_bonus]}
    inputs: [checkpoints]
    params: {warmup_batches: 1, warmup_steps: 4, batches: 2, batch_steps: 4, reference_batches: 1, reference_steps: 8}
  biology: {kind: compare-to-biology, inputs: [strategies]}
  report: {kind: report, inputs: [train, strategies, representation, gradients, biology]}
";

fn pins_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/figure_guard.json")
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(png: &[u8]) -> (u32, u32) {
    assert!(
        png.len() >= 24 && &png[..8] == b"\x89PNG\r\n\x1a\n",
        "not a PNG"
    );
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&png[16..20]), be(&png[20..24]))
}

/// `figure@version` → {blake3, width, height} of its PNG, from the report entry; every figure
/// must have been drawn.
fn figures() -> BTreeMap<String, Value> {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let p = load(PIPELINE, "figures.yaml", &[], &REGISTRY).unwrap();
    let summary = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
    assert_eq!(
        summary.count(|o| matches!(o, Outcome::Ran { .. })),
        p.instances.len(),
        "{:?}",
        summary.outcomes
    );
    let store = Store::new(&dirs.store);
    let report = p
        .instances
        .iter()
        .find(|i| p.stages[i.stage].kind.kind() == "report")
        .unwrap();
    let dir = store.entry_dir("report", &report.key);
    let meta: Meta =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
    assert!(meta.tables.iter().any(|t| t.name == "figures.parquet"));
    let index = Table::read_parquet(&dir.join("figures.parquet")).unwrap();
    let ids = index.strs("figure").unwrap();
    let status = index.strs("status").unwrap();
    let notes = index.strs("note").unwrap();
    let mut out = BTreeMap::new();
    for fig in FIGURES.iter() {
        let k = ids.iter().position(|i| i == fig.id).unwrap();
        assert_eq!(
            status[k], "drawn",
            "the figure guard's study must make every figure draw; {} was skipped: {}",
            fig.id, notes[k]
        );
        let png = std::fs::read(dir.join(format!("{}.png", fig.id))).unwrap();
        let (width, height) = png_size(&png);
        out.insert(
            format!("{}@{}", fig.id, fig.version),
            json!({"blake3": blake3::hash(&png).to_hex().to_string(), "width": width, "height": height}),
        );
    }
    out
}

#[test]
fn every_figure_s_png_matches_the_pins_for_its_version() {
    let got = figures();
    let Some((pinned_all, exact)) = guard::pins(&pins_path(), "figures", &got) else {
        return;
    };
    for (fv, png) in &got {
        let id = fv.split('@').next().unwrap();
        let Some(pinned) = pinned_all.get(fv) else {
            panic!(
                "no pins for {fv}: a new figure or a bumped version; check its drawing and pin it with \
                 MWM_PIPE_UPDATE_PINS=1 cargo test --release --test figure_guard"
            );
        };
        let same = pinned["width"] == png["width"]
            && pinned["height"] == png["height"]
            && (!exact || pinned["blake3"] == png["blake3"]);
        assert!(
            same,
            "the PNG of figure `{id}` changed (pinned {pinned}, now {png}) but its version did not: \
             bump the version of `{id}` (src/report/figs/), then re-pin with MWM_PIPE_UPDATE_PINS=1"
        );
    }
}

/// The figure docs/report.md's "Adding a figure" declares, as written there: its module's
/// `FIGURES`, one `const` and its drawing function (in the report its module would also take one
/// word in `figure_modules!`).
mod adding_a_figure {
    use mwm_pipe::report::figure::{no_tables, Drawing, Figure, Sources, Style};
    use mwm_pipe::report::FigureError;
    use mwm_pipe::schemas::kind;
    use mwm_pipe::schemas::train::Episodes;
    use std::path::Path;

    /// This module's figures (see [`super::FIGURES`]).
    pub const FIGURES: &[&Figure] = &[&FIG99];

    pub const FIG99: Figure = Figure {
        id: "fig99",
        title: "Fig. 99: how many agents the report has",
        version: 1,
        reads: &[kind::TRAIN],
        size: (400, 300),
        summary: no_tables,
        drawing: fig99,
    };

    fn fig99(fig: &Figure, src: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
        let agents = src.tables::<Episodes>()?.len();
        let path = out.join(format!("{}.txt", fig.id));
        std::fs::write(&path, agents.to_string()).map_err(|e| FigureError::Draw {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Ok(Drawing::Drawn {
            caption: format!("{agents} agents"),
            tables: vec![],
        })
    }
}

#[test]
fn the_documented_figure_draws_into_its_cache_entry() {
    use mwm_pipe::report::figure::{Fetched, FigureCache, Origin, Sources, Style};
    let dir = tempfile::tempdir().unwrap();
    let fig = adding_a_figure::FIGURES[0];
    let src = Sources::standalone(&[], fig, "aux", 0);
    let shared = json!({"group_by": "aux", "correlate_steps": 0});
    let origin = Origin {
        pipeline: "guard",
        instance: "report",
        shared: &shared,
        inputs: &[],
    };
    let cache = FigureCache::new(dir.path());
    let key = "0123456789abcdef0123456789abcdef";
    let get = || {
        cache
            .get(fig, &src, &Style::default(), key, &origin)
            .unwrap()
    };
    let (drawn, how) = get();
    assert_eq!(how, Fetched::Drawn);
    assert_eq!(drawn.caption, "0 agents");
    assert_eq!(drawn.files, vec![("fig99.txt".to_string(), b"0".to_vec())]);
    // A store entry of its own, whose meta.json says what it is.
    let entry = cache.entry(fig, key);
    assert_eq!(entry, dir.path().join("figures/fig99").join(key));
    let meta = Store::new(dir.path().join("figures"))
        .verify("fig99", key)
        .unwrap();
    assert_eq!((meta.kind.as_str(), meta.version), ("fig99", 1));
    assert_eq!(meta.params["font"], json!(15));
    assert_eq!(meta.params["group_by"], json!("aux"));
    let cached = cache.load(fig, key).unwrap();
    assert_eq!(
        (&cached.caption, &cached.files),
        (&drawn.caption, &drawn.files)
    );
    assert_eq!(get().1, Fetched::Cached);
    // An edited byte: the entry fails its hashes, is moved aside and drawn again.
    std::fs::write(entry.join("fig99.txt"), b"7").unwrap();
    assert!(cache.load(fig, key).is_err());
    let (again, how) = get();
    assert!(
        matches!(&how, Fetched::Redrawn(why) if why.contains("fig99.txt does not match its recorded BLAKE3 hash")),
        "{how:?}"
    );
    assert_eq!(again.files, drawn.files);
    assert_eq!(std::fs::read(entry.join("fig99.txt")).unwrap(), b"0");
    let trash = std::fs::read_dir(dir.path().join("figures/.trash"))
        .unwrap()
        .count();
    assert_eq!(trash, 1);
}
