//! What the integration tests share (`mod common;`): the built `mwm-pipe` ([`bin`], and [`cmd`] /
//! [`mwm`] on a folder of its own, `<root>/data` and `<root>/reports`), its output as text, and the
//! tiny studies ([`TINY_SEEDS`], [`TINY_AUX`]) that stand for a real one in a second or two.
#![allow(
    dead_code,
    reason = "each test crate compiles this module and uses a part of it"
)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The path of the built `mwm-pipe` (cargo builds it for the integration tests).
pub const EXE: &str = env!("CARGO_BIN_EXE_mwm-pipe");

/// `mwm-pipe`, no argument yet.
pub fn bin() -> Command {
    Command::new(EXE)
}

/// `mwm-pipe --data <root>/data --reports <root>/reports <args…>`, not yet run.
pub fn cmd(root: &Path, args: &[&str]) -> Command {
    let mut c = bin();
    c.arg("--data")
        .arg(root.join("data"))
        .arg("--reports")
        .arg(root.join("reports"))
        .args(args);
    c
}

/// [`cmd`] run to its end.
pub fn mwm(root: &Path, args: &[&str]) -> Output {
    cmd(root, args).output().expect("run mwm-pipe")
}

/// Its stdout then stderr, for assertion messages and searches.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Its stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Its stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Copies the folder `from` to `to`, recursively (a pristine store to damage).
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let dest = to.join(e.file_name());
        if e.path().is_dir() {
            copy_tree(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

/// Two training runs (seeds 0 and 1), their checkpoints at updates 0 and 3, a strategy model on
/// the small labelled tracks and a report of the runs: about a second. [`tiny`] fills in `NAME`,
/// `STEPS` and `LABELS`.
pub const TINY_SEEDS: &str = "name: NAME
matrix:
  seed: {range: [0, 2]}
defaults:
  train: {envs: 20, minibatches: 4, total_steps: STEPS, variant: 4_wall_colors}
stages:
  train:
    kind: train
    foreach: [seed]
    params: {seed: '${seed}'}
  checkpoints:
    kind: checkpoint
    foreach: [seed]
    inputs: [train]
    params: {updates: [0, 3]}
  model:
    kind: strategy-model
    params: {labels: LABELS, trees: 10}
  curves:
    kind: report
    inputs: [train]
";

/// Four training runs (seeds 0 and 1, each without an aux task and with faced_wall), their
/// checkpoints at updates 0 and 3 and a report of the runs, which draws fig01, fig02, fig04 and
/// fig08 and skips the other figures for want of data. [`tiny`] fills in `NAME` and `STEPS`.
pub const TINY_AUX: &str = "name: NAME
matrix:
  seed: {range: [0, 2]}
  aux: [none, faced_wall]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: STEPS, variant: 4_wall_colors}
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params: {seed: '${seed}', aux: '${aux}'}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
    params: {updates: [0, 3]}
  curves:
    kind: report
    inputs: [train]
";

/// The small labelled tracks (tests/fixtures/labels-small) a strategy model learns from.
pub fn labels_small() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/labels-small")
}

/// A tiny study's text: `template` named `name`, each training run `steps` steps long (1280 is
/// four updates), its strategy model (if any) on [`labels_small`].
pub fn tiny(template: &str, name: &str, steps: u64) -> String {
    template
        .replace("NAME", name)
        .replace("STEPS", &steps.to_string())
        .replace("LABELS", labels_small().to_str().unwrap())
}

/// Writes `text` to `<dir>/<name>.yaml` (creating `dir`) and returns that path.
pub fn write_pipeline(dir: &Path, name: &str, text: &str) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join(format!("{name}.yaml"));
    std::fs::write(&file, text).unwrap();
    file.to_str().unwrap().to_string()
}
