//! A mutation fuzzer over the readers of files users bring: the pipeline loader (YAML) and the
//! trajectory, animal-track, activation, labels and trace readers. Each case takes a seed file (the
//! invalid-pipeline corpus, the shipped pipelines, small Parquet tables of each schema, the labels
//! and trace fixtures) and damages it (flipped bits, inserted, deleted and overwritten bytes,
//! truncation, a splice of another seed); whatever comes out, a reader must return a value or an
//! error, never panic. Inputs that once made one panic are kept in tests/fuzz-corpus/ and replayed.
//!
//! CI runs a few hundred cases per reader; `MWM_FUZZ_CASES=N` runs N (docs/reliability.md,
//! "Fuzzing").

use mwm_pipe::analysis::activations::read_activations;
use mwm_pipe::analysis::labels::parse_labels;
use mwm_pipe::analysis::trajectory::{read_episodes, read_tracks, Missing, Reach, Schema};
use mwm_pipe::maze::replay::parse_trace;
use mwm_pipe::pipeline::spec::load;
use mwm_pipe::table::{Column, Table};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// The reach `tool classify --arena circle` gives a pool of radius 75 centred at (75, 75).
const REACH: Reach = Reach {
    centre: [75.0, 75.0],
    max: 150.0,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cases(default: u32) -> u32 {
    std::env::var("MWM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn files(dir: &Path, ext: &str) -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// One damage to a byte string; positions are taken modulo its length.
#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    /// Bytes of another seed (by index) replace a stretch.
    Splice(usize, usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), 0u8..8).prop_map(|(p, b)| Edit::Flip(p, 1 << b)),
        3 => (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Set(p, b)),
        2 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(p, v)| Edit::Insert(p, v)),
        2 => (any::<usize>(), 1usize..64).prop_map(|(p, n)| Edit::Delete(p, n)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        1 => (any::<usize>(), any::<usize>(), 1usize..256).prop_map(|(s, p, n)| Edit::Splice(s, p, n)),
    ]
}

fn apply(seeds: &[Vec<u8>], seed: usize, edits: &[Edit]) -> Vec<u8> {
    let mut b = seeds[seed % seeds.len()].clone();
    for e in edits {
        let at = |p: usize, len: usize| if len == 0 { 0 } else { p % len };
        match e {
            Edit::Flip(p, m) if !b.is_empty() => {
                let i = at(*p, b.len());
                b[i] ^= m;
            }
            Edit::Set(p, v) if !b.is_empty() => {
                let i = at(*p, b.len());
                b[i] = *v;
            }
            Edit::Insert(p, v) => {
                let i = at(*p, b.len() + 1);
                b.splice(i..i, v.iter().copied());
            }
            Edit::Delete(p, n) if !b.is_empty() => {
                let i = at(*p, b.len());
                let end = (i + n).min(b.len());
                b.drain(i..end);
            }
            Edit::Truncate(p) => b.truncate(at(*p, b.len() + 1)),
            Edit::Splice(s, p, n) => {
                let other = &seeds[s % seeds.len()];
                if !other.is_empty() {
                    let from = at(*p, other.len());
                    let piece = &other[from..(from + n).min(other.len())];
                    let i = at(*p, b.len() + 1);
                    let end = (i + piece.len()).min(b.len());
                    b.splice(i..end, piece.iter().copied());
                }
            }
            _ => {}
        }
    }
    b
}

fn config(default: u32) -> ProptestConfig {
    ProptestConfig {
        cases: cases(default),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

// ---- the readers, as each fuzz case and each kept crash calls them ----

fn load_pipeline(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes) {
        let _ = load(text, "fuzz.yaml", &[], &mwm_pipe::stages::REGISTRY);
    }
}

fn read_tables(bytes: &[u8]) {
    let Ok(table) = Table::parquet_from_bytes(bytes.to_vec(), "fuzz.parquet") else {
        return;
    };
    let _ = read_episodes(&table, None, Schema::Agent, "fuzz.parquet");
    let _ = read_episodes(&table, None, Schema::Positions, "fuzz.parquet");
    for m in [Missing::Drop, Missing::Interpolate, Missing::Error] {
        let _ = read_tracks(&table, "fuzz.parquet", m, Some(REACH));
    }
    let _ = read_activations(&table, "fuzz.parquet");
}

fn read_text(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let _ = parse_labels(&text, "fuzz.csv");
    let _ = parse_trace(&text, "fuzz.jsonl");
}

// ---- seeds ----

fn yaml_seeds() -> Vec<Vec<u8>> {
    let mut s = files(&root().join("tests/pipelines/invalid"), "yaml");
    s.extend(files(&root().join("pipelines"), "yaml"));
    s.push(std::fs::read(root().join("tests/browser/pipeline.yaml")).unwrap());
    s
}

/// Small tables of each schema the readers take, written as the tools would read them.
fn parquet_seeds() -> Vec<Vec<u8>> {
    let dir = tempfile::tempdir().unwrap();
    let n = 12;
    let ints = |f: fn(usize) -> i64| Column::I64((0..n).map(f).collect());
    let floats = |f: fn(usize) -> f64| Column::F64((0..n).map(f).collect());
    let trajectory = Table::new("trajectory")
        .with("episode", ints(|i| (i / 4) as i64))
        .with("t", ints(|i| (i % 4) as i64))
        .with("x", floats(|i| 10.0 * i as f64))
        .with("y", floats(|i| 150.0 - i as f64))
        .with("heading", floats(|i| 0.2 * i as f64))
        .with(
            "action",
            Column::OptI64((0..n).map(|i| (i % 4 != 0).then_some(1)).collect()),
        )
        .with(
            "reward",
            Column::OptF64((0..n).map(|i| (i % 4 != 0).then_some(0.0)).collect()),
        );
    let tracks = Table::new("tracks")
        .with("episode", ints(|i| (i / 6) as i64))
        .with("t", ints(|i| (i % 6) as i64))
        .with(
            "x",
            Column::OptF64((0..n).map(|i| (i != 3).then_some(i as f64)).collect()),
        )
        .with("y", floats(|i| 2.0 * i as f64))
        .with("time", floats(|i| 0.04 * (i % 6) as f64));
    let activations = Table::new("activations")
        .with("episode", ints(|_| 0))
        .with("t", ints(|i| (i / 2) as i64))
        .with("x", floats(|i| 25.0 * i as f64))
        .with("y", floats(|i| 20.0 * i as f64))
        .with("heading", floats(|i| 0.5 * i as f64))
        .with("unit", ints(|i| (i % 2) as i64))
        .with("activation", floats(|i| (i as f64).sin()));
    let mut out = Vec::new();
    for t in [trajectory, tracks, activations] {
        let p = dir.path().join("t.parquet");
        t.write_parquet(&p).unwrap();
        out.push(std::fs::read(&p).unwrap());
    }
    out.push(std::fs::read(root().join("tests/fixtures/representation/expected.parquet")).unwrap());
    out
}

fn text_seeds() -> Vec<Vec<u8>> {
    let trace =
        std::fs::read_to_string(root().join("tests/fixtures/golden/4_wall_colors.jsonl")).unwrap();
    let first: Vec<&str> = trace.lines().take(2).collect();
    vec![
        std::fs::read(root().join("tests/fixtures/labels-small/labels.csv")).unwrap(),
        first.join("\n").into_bytes(),
    ]
}

proptest! {
    #![proptest_config(config(400))]
    #[test]
    fn the_pipeline_loader_never_panics(seed in any::<usize>(), edits in prop::collection::vec(edit(), 1..6)) {
        thread_local!(static SEEDS: Vec<Vec<u8>> = yaml_seeds());
        let bytes = SEEDS.with(|s| apply(s, seed, &edits));
        load_pipeline(&bytes);
    }
}

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn the_table_readers_never_panic(seed in any::<usize>(), edits in prop::collection::vec(edit(), 1..4)) {
        thread_local!(static SEEDS: Vec<Vec<u8>> = parquet_seeds());
        let bytes = SEEDS.with(|s| apply(s, seed, &edits));
        read_tables(&bytes);
    }
}

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn the_labels_and_trace_readers_never_panic(seed in any::<usize>(), edits in prop::collection::vec(edit(), 1..6)) {
        thread_local!(static SEEDS: Vec<Vec<u8>> = text_seeds());
        let bytes = SEEDS.with(|s| apply(s, seed, &edits));
        read_text(&bytes);
    }
}

#[test]
fn the_unmutated_seeds_read_as_they_should() {
    // The seeds are what the readers take: mutations start from valid inputs, not from noise.
    let seeds = parquet_seeds();
    let table = |i: usize| Table::parquet_from_bytes(seeds[i].clone(), "seed").unwrap();
    assert_eq!(
        read_episodes(&table(0), None, Schema::Agent, "seed")
            .unwrap()
            .len(),
        3
    );
    let (tracks, repairs) = read_tracks(&table(1), "seed", Missing::Drop, None).unwrap();
    assert_eq!((tracks.len(), repairs.dropped), (2, 1));
    let sets = read_activations(&table(2), "seed").unwrap();
    assert_eq!(sets.groups.len(), 1, "both units observe the same steps");
    assert_eq!(sets.groups[0].0, [0, 1]);
    let text = text_seeds();
    assert!(!parse_labels(&String::from_utf8_lossy(&text[0]), "seed")
        .unwrap()
        .is_empty());
    assert_eq!(
        parse_trace(&String::from_utf8_lossy(&text[1]), "seed")
            .unwrap()
            .len(),
        2
    );
    let valid = std::fs::read_to_string(root().join("tests/browser/pipeline.yaml")).unwrap();
    assert!(load(&valid, "p.yaml", &[], &mwm_pipe::stages::REGISTRY).is_ok());
}

#[test]
fn inputs_that_once_crashed_a_reader_are_read_without_panicking() {
    // tests/fuzz-corpus/<reader>/: the pipeline loader (yaml), the Parquet table readers (parquet)
    // and the labels/trace readers (text).
    let dir = root().join("tests/fuzz-corpus");
    let mut replayed = 0;
    for (sub, read) in [
        ("yaml", load_pipeline as fn(&[u8])),
        ("parquet", read_tables),
        ("text", read_text),
    ] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let path = e.unwrap().path();
            if path.file_name().is_some_and(|n| n == "README.md") {
                continue;
            }
            read(&std::fs::read(&path).unwrap());
            replayed += 1;
        }
    }
    assert!(replayed > 0, "the corpus has inputs to replay");
}
