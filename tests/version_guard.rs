//! The version guard: a tiny pipeline through every stage kind, its output tables' values pinned per
//! (kind, version) in tests/fixtures/version_guard.json. A kind whose tables change while its
//! `VERSION` stays fails here, naming the kind to bump; a bumped kind needs new pins
//! (`MWM_PIPE_UPDATE_PINS=1 cargo test --release --test version_guard`).
//!
//! Exact hashes are compared on machines with the CPU features the pins were made with (glibc picks
//! libm variants by CPU feature, which may differ in a last bit); elsewhere every table's schema and
//! row count are compared.

mod guard;

use guard::Quiet;
use mwm_pipe::pipeline::exec::{self, Dirs, Outcome, RunOptions};
use mwm_pipe::pipeline::spec::load;
use mwm_pipe::pipeline::store::{Meta, Store};
use mwm_pipe::stages::REGISTRY;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;

const PIPELINE: &str = "name: guard
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 1280, variant: 4_wall_colors, seed: 1, aux: faced_wall}
stages:
  train: {kind: train}
  checkpoints: {kind: checkpoint, inputs: [train], params: {updates: [0, 3]}}
  rollouts: {kind: rollout-collect, inputs: [checkpoints], params: {starts: representation_rim}}
  model: {kind: strategy-model, params: {labels: tests/fixtures/labels-small, trees: 10}}
  strategies: {kind: classify, inputs: [rollouts, model]}
  curves: {kind: report, inputs: [train, strategies]}
  representation: {kind: representation-score, inputs: [checkpoints, strategies]}
  gradients: {kind: gradient-cosine, inputs: [checkpoints], params: {warmup_batches: 1, warmup_steps: 4, batches: 2, batch_steps: 4, reference_batches: 1, reference_steps: 8}}
  biology: {kind: compare-to-biology, inputs: [strategies]}
  findings: {kind: findings, inputs: [curves]}
";

fn pins_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/version_guard.json")
}

/// `kind@version` → table → {blake3, rows, columns}.
fn outputs() -> BTreeMap<String, Value> {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let p = load(PIPELINE, "guard.yaml", &[], &REGISTRY).unwrap();
    let summary = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
    assert_eq!(
        summary.count(|o| matches!(o, Outcome::Ran { .. })),
        p.instances.len(),
        "{:?}",
        summary.outcomes
    );
    let store = Store::new(&dirs.store);
    let mut out = BTreeMap::new();
    for inst in &p.instances {
        let stage = p.stages[inst.stage].kind;
        let dir = store.entry_dir(stage.kind(), &inst.key);
        let meta: Meta =
            serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
        let mut tables = serde_json::Map::new();
        for t in &meta.tables {
            let table = mwm_pipe::table::Table::read_parquet(&dir.join(&t.name)).unwrap();
            let columns: Vec<String> = table
                .columns
                .iter()
                .map(|(n, c)| format!("{n}: {}", c.column_type().arrow_name()))
                .collect();
            // The values only: table metadata carries the git revision, which changes every commit.
            let content = blake3::hash(format!("{:?}", table.columns).as_bytes());
            tables.insert(
                t.name.clone(),
                json!({"blake3": content.to_hex().to_string(), "rows": t.rows, "columns": columns.join(", ")}),
            );
        }
        out.insert(
            format!("{}@{}", stage.kind(), stage.version()),
            Value::Object(tables),
        );
    }
    out
}

#[test]
fn every_kind_s_outputs_match_the_pins_for_its_version() {
    let got = outputs();
    for kind in REGISTRY.kinds() {
        assert!(
            got.keys()
                .any(|k| k.starts_with(&format!("{}@", kind.kind()))),
            "the guard pipeline must run every kind; add `{}` to it",
            kind.kind()
        );
    }
    let Some((pinned_all, exact)) = guard::pins(&pins_path(), "kinds", &got) else {
        return;
    };
    for (kv, tables) in &got {
        let kind = kv.split('@').next().unwrap();
        let Some(pinned) = pinned_all.get(kv) else {
            panic!(
                "no pins for {kv}: a new kind or a bumped version; check its outputs and pin them with \
                 MWM_PIPE_UPDATE_PINS=1 cargo test --release --test version_guard"
            );
        };
        for (name, t) in tables.as_object().unwrap() {
            let p = &pinned[name];
            let same = p["columns"] == t["columns"]
                && p["rows"] == t["rows"]
                && (!exact || p["blake3"] == t["blake3"]);
            assert!(
                same,
                "the outputs of stage kind `{kind}` changed ({name}: pinned {p}, now {t}) but its version did not: \
                 bump `VERSION` of `{kind}` (src/stages/), then re-pin with MWM_PIPE_UPDATE_PINS=1"
            );
        }
        assert_eq!(
            pinned.as_object().unwrap().len(),
            tables.as_object().unwrap().len(),
            "stage kind `{kind}` returns other tables than pinned: bump its `VERSION`"
        );
    }
}
