//! `mwm-pipe tool score` against an independent implementation of §I
//! (tests/python/representation_reference.py, numpy + scipy, written from the spec's text): its
//! scores of synthetic units (a place cell, a head-direction cell, noise, a constant unit, a mixed
//! unit) along random-walk trajectories, shipped with the activation table it scored.

use mwm_pipe::table::{Column, Table};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/representation")
        .join(name)
}

fn score(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mwm-pipe"))
        .args(["tool", "score"])
        .args(args)
        .output()
        .unwrap()
}

/// A column as plain values (polars writes every column as nullable).
fn floats(t: &Table, name: &str) -> Vec<f64> {
    match t.column(name).unwrap() {
        Column::F64(v) => v.clone(),
        Column::OptF64(v) => v.iter().map(|x| x.unwrap()).collect(),
        c => panic!("{name}: {:?}", c.column_type()),
    }
}

fn ints(t: &Table, name: &str) -> Vec<i64> {
    match t.column(name).unwrap() {
        Column::I64(v) => v.clone(),
        Column::OptI64(v) => v.iter().map(|x| x.unwrap()).collect(),
        c => panic!("{name}: {:?}", c.column_type()),
    }
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn scores_match_the_independent_reference_and_the_constant_unit_scores_zero() {
    let dir = tempfile::tempdir().unwrap();
    let (out, maps) = (
        dir.path().join("scores.parquet"),
        dir.path().join("maps.parquet"),
    );
    let o = score(&[
        "--activations",
        path(&fixture("activations.parquet")),
        "--out",
        path(&out),
        "--maps",
        path(&maps),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ours = Table::read_parquet(&out).unwrap();
    let expected = Table::read_parquet(&fixture("expected.parquet")).unwrap();
    assert_eq!(ints(&ours, "unit"), ints(&expected, "unit"));
    for col in ["spatial_score", "direction_score", "spatial_info", "mvl"] {
        for (k, (a, b)) in floats(&ours, col)
            .iter()
            .zip(floats(&expected, col))
            .enumerate()
        {
            assert!(
                (a - b).abs() < 1e-9,
                "unit {k} {col}: ours {a}, reference {b}"
            );
        }
    }
    // The place cell (unit 0) beats noise (unit 2) on space, the head-direction cell (1) on heading.
    let s = ours.f64s("spatial_score").unwrap();
    let d = ours.f64s("direction_score").unwrap();
    assert!(s[0] > s[2] + 0.15 && d[1] > d[2] + 0.4, "{s:?} {d:?}");
    // Unit 3 is constant: every score 0 (docs/representation.md).
    for col in ["spatial_score", "direction_score", "spatial_info", "mvl"] {
        assert_eq!(ours.f64s(col).unwrap()[3], 0.0, "{col}");
    }
    let m = Table::read_parquet(&maps).unwrap();
    assert_eq!(m.num_rows(), 5 * (900 + 100));
    let kinds = m.strs("kind").unwrap();
    assert_eq!(kinds.iter().filter(|k| *k == "spatial").count(), 5 * 900);
}

#[test]
fn a_bad_activation_table_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let t = Table::read_parquet(&fixture("activations.parquet")).unwrap();
    let out = dir.path().join("scores.parquet");
    std::fs::write(&out, b"an earlier result").unwrap();
    let mut cases: Vec<(&str, Table, &str)> = Vec::new();
    let mut nan = t.clone();
    let mut v = floats(&t, "activation");
    v[17] = f64::NAN;
    nan.columns
        .iter_mut()
        .find(|(n, _)| n == "activation")
        .unwrap()
        .1 = Column::F64(v);
    cases.push(("nan", nan, "`activation` is NaN in row 17"));
    let mut no_heading = t.clone();
    no_heading.columns.retain(|(n, _)| n != "heading");
    cases.push(("missing", no_heading, "column `heading` is missing"));
    let empty = Table {
        columns: t
            .columns
            .iter()
            .map(|(n, c)| {
                let c = match c {
                    Column::I64(_) | Column::OptI64(_) => Column::I64(vec![]),
                    _ => Column::F64(vec![]),
                };
                (n.clone(), c)
            })
            .collect(),
        ..t.clone()
    };
    cases.push(("empty", empty, "has no rows"));
    for (name, table, message) in cases {
        let input = dir.path().join(format!("{name}.parquet"));
        table.write_parquet(&input).unwrap();
        let o = score(&["--activations", path(&input), "--out", path(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}");
        assert!(
            err.contains(message) && err.contains(path(&input)),
            "{name}: {err}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), b"an earlier result", "{name}");
    }
}
