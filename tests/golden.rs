//! Conformance: every reference trace in tests/fixtures/golden (recorded from the authors' Python
//! environment) replays within 1e-6, under both code revisions.

use mwm_pipe::envs::replay::{read_trace_file, replay_episode, TOLERANCE};
use mwm_pipe::maze::Revision;
use std::path::PathBuf;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden")
}

#[test]
fn every_golden_trace_replays_exactly() {
    let dir = golden_dir();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (the golden traces are part of the repository)",
                dir.display()
            )
        })
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "jsonl"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 7,
        "expected one trace file per variant, found {}",
        files.len()
    );
    let mut episodes = 0;
    for file in &files {
        for ep in read_trace_file(file).unwrap() {
            for rev in [Revision::Training, Revision::PpoAux] {
                let r = replay_episode(&ep, rev, TOLERANCE);
                assert_eq!(
                    r.mismatches,
                    0,
                    "{}:{} {rev:?}: {:?}",
                    file.display(),
                    r.line,
                    r.first_mismatch
                );
                assert!(
                    r.max_abs() <= TOLERANCE,
                    "{}:{} {rev:?}: {}",
                    file.display(),
                    r.line,
                    r.max_abs()
                );
            }
            episodes += 1;
        }
    }
    assert!(episodes >= 14);
}

#[test]
fn a_corrupted_trace_is_reported_as_mismatch() {
    let file = golden_dir().join("north_poster.jsonl");
    let mut eps = read_trace_file(&file).unwrap();
    let ep = &mut eps[0];
    ep.steps[5].obs[13] += 1e-5;
    ep.steps[9].pose.x += 1e-3;
    ep.steps[20].done = !ep.steps[20].done;
    let r = replay_episode(ep, Revision::Training, TOLERANCE);
    assert_eq!(r.mismatches, 3);
    assert!(r.first_mismatch.unwrap().starts_with("step 6: obs[13]"));
}
