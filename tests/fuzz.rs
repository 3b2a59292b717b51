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
use mwm_pipe::envs::replay::parse_trace;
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

// ---- structure-aware: pipeline files and tool tables built from their grammar (issue 29) ----
//
// The mutation fuzzer above mostly breaks the syntax, so the loader's checks of well-formed files
// with bad values (`width: 50000`, `where: {aux: []}`, defaults of an absent kind) were never
// reached. These generators build valid-looking YAML trees — stages of every kind with their
// real param names, matrix axes, foreach lists, where filters, defaults, inputs — and fill them
// with hostile values; and tables of the tools' schemas with hostile columns. Whatever loads must
// then be usable: every train instance's config is checked for the memory it would need, and a
// small one is built.

/// A hostile scalar, as YAML text.
fn hostile_scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(".nan".to_string()),
        Just(".inf".to_string()),
        Just("-.inf".to_string()),
        Just("1e308".to_string()),
        Just("1e300".to_string()),
        Just("1e-300".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("''".to_string()),
        Just("null".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        Just("true".to_string()),
        Just("50000".to_string()),
        Just("1000000000".to_string()),
        Just("18446744073709551616".to_string()),
        Just("'${seed}'".to_string()),
        Just("'${nope}'".to_string()),
        Just("/dev/zero".to_string()),
        (0u64..5000).prop_map(|v| v.to_string()),
        (-1e6f64..1e6).prop_map(|v| format!("{v:e}")),
        "[a-z_]{1,12}",
        "[ -~]{0,20}".prop_map(|s| format!("'{}'", s.replace('\'', "''"))),
        prop::collection::vec(0u64..300, 0..4).prop_map(|v| format!("{v:?}")),
    ]
}

/// Every kind with its param names (from the registry: a new param is fuzzed without an edit).
fn kinds() -> Vec<(&'static str, Vec<&'static str>)> {
    mwm_pipe::stages::REGISTRY
        .kinds()
        .iter()
        .map(|k| (k.kind(), k.params().iter().map(|d| d.name).collect()))
        .collect()
}

/// One generated stage: kind index, params (name index or a made-up name, value), foreach axes
/// (by index, a misspelling when out of range), where lists, inputs (by stage index).
type StageGen = (
    usize,
    Vec<(usize, String)>,
    Vec<usize>,
    Vec<(usize, Vec<usize>)>,
    Vec<usize>,
);

fn stage_gen() -> impl Strategy<Value = StageGen> {
    (
        any::<usize>(),
        prop::collection::vec((any::<usize>(), hostile_scalar()), 0..5),
        prop::collection::vec(0usize..4, 0..3),
        prop::collection::vec((0usize..4, prop::collection::vec(0usize..4, 0..3)), 0..2),
        prop::collection::vec(0usize..6, 0..3),
    )
}

/// A pipeline file from generated parts.
fn pipeline_text(
    axes: &[(String, Vec<String>)],
    defaults: &[(usize, Vec<(usize, String)>)],
    stages: &[StageGen],
) -> String {
    let kinds = kinds();
    let axis_name = |i: usize| {
        axes.get(i)
            .map_or_else(|| "sede".to_string(), |(n, _)| n.clone())
    };
    let param = |kind: usize, i: usize| {
        let names = &kinds[kind % kinds.len()].1;
        if names.is_empty() || i % 7 == 6 {
            "lerning_rate".to_string()
        } else {
            names[i % names.len()].to_string()
        }
    };
    let mut y = String::from("name: fuzz\n");
    if !axes.is_empty() {
        y.push_str("matrix:\n");
        for (name, values) in axes {
            y.push_str(&format!("  {name}: [{}]\n", values.join(", ")));
        }
    }
    if !defaults.is_empty() {
        y.push_str("defaults:\n");
        for (k, params) in defaults {
            let kind = k % kinds.len();
            let body: Vec<String> = params
                .iter()
                .map(|(p, v)| format!("{}: {v}", param(kind, *p)))
                .collect();
            y.push_str(&format!("  {}: {{{}}}\n", kinds[kind].0, body.join(", ")));
        }
    }
    y.push_str("stages:\n");
    for (n, (k, params, foreach, filter, inputs)) in stages.iter().enumerate() {
        let kind = k % kinds.len();
        y.push_str(&format!("  s{n}:\n    kind: {}\n", kinds[kind].0));
        if !params.is_empty() {
            let body: Vec<String> = params
                .iter()
                .map(|(p, v)| format!("{}: {v}", param(kind, *p)))
                .collect();
            y.push_str(&format!("    params: {{{}}}\n", body.join(", ")));
        }
        if !foreach.is_empty() {
            let names: Vec<String> = foreach.iter().map(|&a| axis_name(a)).collect();
            y.push_str(&format!("    foreach: [{}]\n", names.join(", ")));
        }
        if !filter.is_empty() {
            let body: Vec<String> = filter
                .iter()
                .map(|(a, keep)| {
                    let values: Vec<String> = keep
                        .iter()
                        .map(|&v| {
                            axes.get(*a)
                                .and_then(|(_, vs)| vs.get(v).cloned())
                                .unwrap_or_else(|| "zz".into())
                        })
                        .collect();
                    format!("{}: [{}]", axis_name(*a), values.join(", "))
                })
                .collect();
            y.push_str(&format!("    where: {{{}}}\n", body.join(", ")));
        }
        if !inputs.is_empty() {
            let names: Vec<String> = inputs.iter().map(|i| format!("s{i}")).collect();
            y.push_str(&format!("    inputs: [{}]\n", names.join(", ")));
        }
    }
    y
}

/// Loads `text`; an error must name the file and a line; what loads must be runnable as far as
/// its training configs go (bounded memory, a small one builds).
fn load_generated(text: &str) -> Result<(), TestCaseError> {
    let p = match load(text, "fuzz.yaml", &[], &mwm_pipe::stages::REGISTRY) {
        Ok(p) => p,
        Err(e) => {
            let shown = e.to_string();
            prop_assert!(shown.starts_with("fuzz.yaml:"), "{shown}\n{text}");
            return Ok(());
        }
    };
    for inst in &p.instances {
        if p.stages[inst.stage].kind.kind() != "train" {
            continue;
        }
        let object: serde_json::Map<String, serde_json::Value> =
            inst.params.clone().into_iter().collect();
        let params: mwm_pipe::agent::params::TrainParams =
            serde_json::from_value(serde_json::Value::Object(object)).unwrap();
        let config = params.to_config().unwrap();
        let (bytes, _) = config.memory_bytes();
        prop_assert!(bytes < u64::MAX, "{text}");
        if bytes < 256 << 20 && params.width <= 64 && params.envs <= 200 {
            mwm_pipe::agent::ppo::Trainer::new(config).unwrap();
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(2000))]
    #[test]
    fn generated_pipelines_load_or_fail_at_a_line_and_what_loads_can_start(
        axes in prop::collection::vec(
            ("[a-z]{1,6}", prop::collection::vec(prop_oneof![(0i64..100).prop_map(|v| v.to_string()), "[a-z_]{1,8}"], 0..4)),
            0..3),
        defaults in prop::collection::vec((any::<usize>(), prop::collection::vec((any::<usize>(), hostile_scalar()), 0..4)), 0..3),
        stages in prop::collection::vec(stage_gen(), 1..5),
    ) {
        load_generated(&pipeline_text(&axes, &defaults, &stages))?;
    }
}

/// A column of a tool table: the right name and type with hostile values, or a wrong type.
fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0f64..310.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e308),
        1 => Just(-1e308),
        1 => Just(0.0),
    ]
}

fn hostile_i64() -> impl Strategy<Value = i64> {
    prop_oneof![
        6 => 0i64..8,
        1 => Just(-5i64),
        1 => Just(i64::MAX),
        1 => Just(i64::MIN),
    ]
}

/// Rows of (episode, t, x, y, heading, action, reward, unit, activation), nullable where the
/// schemas allow nulls.
type Row = (i64, i64, f64, f64, f64, Option<i64>, Option<f64>, i64, f64);

fn rows() -> impl Strategy<Value = Vec<Row>> {
    prop::collection::vec(
        (
            hostile_i64(),
            hostile_i64(),
            hostile_f64(),
            hostile_f64(),
            hostile_f64(),
            prop::option::of(hostile_i64()),
            prop::option::of(hostile_f64()),
            0i64..3,
            hostile_f64(),
        ),
        0..60,
    )
}

proptest! {
    #![proptest_config(config(2000))]
    #[test]
    fn generated_tool_tables_are_classified_scored_or_refused(
        rows in rows(),
        ordered in any::<bool>(),
        drop in prop::option::of(0usize..9),
    ) {
        let mut rows = rows;
        if ordered {
            // Mostly well-formed: episodes counted from t = 0, in order.
            let mut t = 0;
            for (k, r) in rows.iter_mut().enumerate() {
                r.0 = (k / 7) as i64;
                r.1 = t;
                t = if k % 7 == 6 { 0 } else { t + 1 };
            }
        }
        let names = ["episode", "t", "x", "y", "heading", "action", "reward", "unit", "activation"];
        let col = |k: usize| -> Column {
            match k {
                0 => Column::I64(rows.iter().map(|r| r.0).collect()),
                1 => Column::I64(rows.iter().map(|r| r.1).collect()),
                2 => Column::F64(rows.iter().map(|r| r.2).collect()),
                3 => Column::F64(rows.iter().map(|r| r.3).collect()),
                4 => Column::F64(rows.iter().map(|r| r.4).collect()),
                5 => Column::OptI64(rows.iter().map(|r| r.5).collect()),
                6 => Column::OptF64(rows.iter().map(|r| r.6).collect()),
                7 => Column::I64(rows.iter().map(|r| r.7).collect()),
                _ => Column::F64(rows.iter().map(|r| r.8).collect()),
            }
        };
        let mut table = Table::new("generated");
        for (k, name) in names.iter().enumerate() {
            if drop != Some(k) {
                table = table.with(name, col(k));
            }
        }
        if let Ok(episodes) = read_episodes(&table, None, Schema::Agent, "gen.parquet") {
            let rules = mwm_pipe::analysis::strategy::Rules::default();
            for e in &episodes {
                let f = mwm_pipe::analysis::strategy::features(e);
                let _ = rules.classify(&f);
            }
        }
        for m in [Missing::Drop, Missing::Interpolate, Missing::Error] {
            let _ = read_tracks(&table, "gen.parquet", m, Some(REACH));
        }
        if let Ok(sets) = read_activations(&table, "gen.parquet") {
            let options = mwm_pipe::analysis::representation::MapOptions::parse(
                &mwm_pipe::analysis::representation::MapNames::default(),
            )
            .unwrap();
            let _ = mwm_pipe::analysis::activations::score_table_units(&sets, options);
        }
    }
}
