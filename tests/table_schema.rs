//! `table_schema!` (one column list → declaration, writer, reader) and the shared
//! `CheckpointSelection` params fragment, as the stage kinds use them.

use mwm_pipe::pipeline::stage::{check_outputs, ParamValue, StageOutput};
use mwm_pipe::table::ColumnType;
use mwm_pipe::table::Table;
use mwm_pipe::yaml::Scalar;

const EXTRA: [&str; 2] = ["alpha", "beta"];

mwm_pipe::table_schema! {
    /// Every element type, a column named by a keyword, and a tail of named columns.
    struct Everything = "everything" {
        a: u32,
        b: u64,
        c: i64,
        d: f32,
        e: f64,
        f: bool,
        g: String,
        h: Vec<f32>,
        i: Vec<f64>,
        j: Vec<u64>,
        k: Option<i64>,
        ret as "return": Option<f64>;
        ..extra: f64 = EXTRA
    }
}

fn sample() -> Everything {
    Everything {
        a: vec![1, 2],
        b: vec![3, u64::MAX],
        c: vec![-4, 5],
        d: vec![0.5, f32::NAN],
        e: vec![-0.0, 1e300],
        f: vec![true, false],
        g: vec!["x".into(), String::new()],
        h: vec![vec![1.0], vec![]],
        i: vec![vec![], vec![2.0, 3.0]],
        j: vec![vec![7, 8], vec![9]],
        k: vec![None, Some(6)],
        ret: vec![Some(f64::NAN), None],
        extra: vec![vec![10.0, 11.0], vec![12.0, 13.0]],
    }
}

#[test]
fn the_declaration_is_what_the_writer_writes() {
    use ColumnType::*;
    let decl = Everything::decl();
    assert_eq!(decl.name, "everything");
    let want = [
        ("a", U32),
        ("b", U64),
        ("c", I64),
        ("d", F32),
        ("e", F64),
        ("f", Bool),
        ("g", Str),
        ("h", ListF32),
        ("i", ListF64),
        ("j", ListU64),
        ("k", OptI64),
        ("return", OptF64),
        ("alpha", F64),
        ("beta", F64),
    ];
    assert_eq!(decl.columns, want);
    assert_eq!(Everything::COLUMNS, &want[..12], "the fixed columns");
    let table = sample().into_table();
    let written: Vec<(&str, ColumnType)> = table
        .columns
        .iter()
        .map(|(n, c)| (n.as_str(), c.column_type()))
        .collect();
    assert_eq!(written, want);
    assert_eq!(table.f64s("beta").unwrap(), &vec![12.0, 13.0]);
    let out = StageOutput {
        tables: vec![table],
        ..Default::default()
    };
    assert_eq!(check_outputs("test", &[decl], &out), Ok(()));
}

#[test]
fn the_reader_reads_back_what_the_writer_wrote_through_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("everything.parquet");
    let table = sample().into_table().with_meta("seed", "3");
    table.write_parquet(&path).unwrap();
    let back = Table::read_parquet(&path).unwrap();
    let typed = Everything::from_table(&back).unwrap();
    assert!(typed.d[1].is_nan() && typed.ret[0].unwrap().is_nan());
    assert_eq!(typed.extra, vec![vec![10.0, 11.0], vec![12.0, 13.0]]);
    let mut again = typed.into_table();
    again.metadata = back.metadata.clone();
    assert_eq!(again, table, "bitwise equal, NaN included");
}

#[test]
fn the_reader_names_the_table_and_the_column_it_cannot_read() {
    let mut t = sample().into_table();
    t.columns.retain(|(n, _)| n != "return");
    let e = Everything::from_table(&t).unwrap_err().to_string();
    assert_eq!(e, "everything: column `return` is missing");
    let mut t = sample().into_table();
    t.columns.retain(|(n, _)| n != "beta");
    let e = Everything::from_table(&t).unwrap_err().to_string();
    assert_eq!(e, "everything: column `beta` is missing");
    let mut t = sample().into_table();
    t.columns[0].1 = mwm_pipe::table::Column::F64(vec![1.0, 2.0]);
    let e = Everything::from_table(&t).unwrap_err().to_string();
    assert_eq!(e, "everything: column `a` has type f64, expected u32");
}

/// The kinds that select checkpoints, all through the one `CheckpointSelection` fragment.
const SELECTING: [&str; 4] = [
    "checkpoint",
    "rollout-collect",
    "representation-score",
    "gradient-cosine",
];

#[test]
fn every_kind_that_selects_checkpoints_lists_the_fragment_first_with_one_doc() {
    let registry = mwm_pipe::stages::REGISTRY;
    let docs: Vec<_> = SELECTING
        .iter()
        .map(|k| registry.find(k).unwrap().params())
        .collect();
    for (kind, d) in SELECTING.iter().zip(&docs) {
        let names: Vec<&str> = d.iter().take(2).map(|p| p.name).collect();
        assert_eq!(names, ["steps", "updates"], "{kind}");
        assert_eq!(d[0].ty, "list of integer ≥ 0 or null", "{kind}");
        assert_eq!((&d[0].default[..], &d[1].default[..]), ("null", "null"));
        assert_eq!(
            d[..2],
            docs[0][..2],
            "{kind}: the same docs as checkpoint's"
        );
    }
    assert!(docs[0][0]
        .doc
        .starts_with("Env steps: for each, the saved update nearest"));
}

fn list(items: &[Scalar]) -> ParamValue {
    ParamValue::List(items.to_vec())
}

#[test]
fn the_fragment_s_params_resolve_flat_and_its_errors_name_the_param() {
    for kind in SELECTING {
        let stage = mwm_pipe::stages::REGISTRY.find(kind).unwrap();
        let canonical = stage
            .resolve(&[(
                "steps".into(),
                list(&[Scalar::Int(0), Scalar::Str("1e5".into())]),
            )])
            .unwrap();
        assert_eq!(
            canonical["steps"],
            serde_json::json!([0, 100_000]),
            "{kind}"
        );
        assert_eq!(canonical["updates"], serde_json::Value::Null, "{kind}");
        let e = stage
            .resolve(&[(
                "updates".into(),
                list(&[Scalar::Int(0), Scalar::Str("soon".into())]),
            )])
            .unwrap_err();
        assert_eq!(e.param, "updates", "{kind}: {e:?}");
        assert!(
            e.message.contains("\"soon\" is not a whole number ≥ 0"),
            "{kind}: {e:?}"
        );
        let both = [
            ("steps".to_string(), list(&[Scalar::Int(0)])),
            ("updates".to_string(), list(&[Scalar::Int(0)])),
        ];
        let e = stage.resolve(&both).unwrap_err();
        assert_eq!(
            (e.param.as_str(), e.message.as_str()),
            ("updates", "give either `steps` or `updates`, not both"),
            "{kind}"
        );
    }
    let e = mwm_pipe::stages::REGISTRY
        .find("rollout-collect")
        .unwrap()
        .resolve(&[("seed".into(), ParamValue::Scalar(Scalar::Str("x".into())))])
        .unwrap_err();
    assert_eq!(e.param, "seed", "a param outside the fragment: {e:?}");
}
