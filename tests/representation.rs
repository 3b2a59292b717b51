//! `mwm-pipe tool score` against an independent implementation of §I
//! (tests/python/representation_reference.py, numpy + scipy, written from the spec's text and, for
//! the truncated Gaussian map kernel, from the original script's `gaussian_smooth`): its scores of
//! synthetic units (a place cell, a head-direction cell, noise, a constant unit, a mixed unit) along
//! random-walk trajectories, shipped with the activation table it scored.

mod common;
use common::bin;
use mwm_pipe::table::{Column, Table};
use std::path::{Path, PathBuf};
use std::process::Output;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/representation")
        .join(name)
}

fn score(args: &[&str]) -> Output {
    bin().args(["tool", "score"]).args(args).output().unwrap()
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
        "--spatial-kernel",
        "exponential",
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
fn the_truncated_gaussian_kernel_the_default_matches_the_reference_maps_and_scores() {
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
    let expected = Table::read_parquet(&fixture("expected_gaussian.parquet")).unwrap();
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
    // The reference scored its maps in the script's layout (rows at reversed y); ours are not
    // reversed, so equal scores also say the reversal does not matter. The maps themselves,
    // flipped back by the reference, agree cell by cell.
    let m = Table::read_parquet(&maps).unwrap();
    let (unit, kind, cell, value) = (
        m.i64s("unit").unwrap(),
        m.strs("kind").unwrap(),
        m.i64s("cell").unwrap(),
        m.f64s("value").unwrap(),
    );
    let reference = Table::read_parquet(&fixture("expected_gaussian_maps.parquet")).unwrap();
    let mut want = std::collections::HashMap::new();
    for ((u, c), v) in ints(&reference, "unit")
        .into_iter()
        .zip(ints(&reference, "cell"))
        .zip(floats(&reference, "value"))
    {
        want.insert((u, c), v);
    }
    let spatial: Vec<usize> = (0..m.num_rows())
        .filter(|&r| kind[r] == "spatial")
        .collect();
    assert_eq!(spatial.len(), want.len());
    for &r in &spatial {
        let w = want[&(unit[r], cell[r])];
        assert!(
            (value[r] - w).abs() < 1e-9,
            "unit {} cell {}: ours {}, reference {w}",
            unit[r],
            cell[r],
            value[r]
        );
    }
    // The walks leave grid points with no step within the kernel's reach (weight > 0.1, d < 21.46):
    // there every map reads activation 0, i.e. minus the map's mean after mean subtraction, one
    // value per unit.
    let act = Table::read_parquet(&fixture("activations.parquet")).unwrap();
    let (x, y) = (floats(&act, "x"), floats(&act, "y"));
    let empty: Vec<i64> = (0..900)
        .filter(|c| {
            let (cx, cy) = (5.0 + 10.0 * (c % 30) as f64, 5.0 + 10.0 * (c / 30) as f64);
            x.iter()
                .zip(&y)
                .all(|(a, b)| (-((a - cx).powi(2) + (b - cy).powi(2)) / 200.0).exp() <= 0.1)
        })
        .collect();
    assert!(empty.len() > 10, "{} empty grid points", empty.len());
    for u in [0, 1, 2, 4] {
        let at: Vec<f64> = empty.iter().map(|&c| want[&(u, c)]).collect();
        assert!(
            at.iter().all(|v| (v - at[0]).abs() < 1e-12) && at[0] != 0.0,
            "unit {u}: {at:?}"
        );
    }
    // The exponential kernel scores the same steps differently.
    let exponential = Table::read_parquet(&fixture("expected.parquet")).unwrap();
    let (g, e) = (
        ours.f64s("spatial_score").unwrap(),
        floats(&exponential, "spatial_score"),
    );
    assert!((g[2] - e[2]).abs() > 0.05, "{g:?} {e:?}");
    // An unknown kernel or a bad σ is refused naming its flag.
    for (flag, value) in [("--spatial-kernel", "box"), ("--spatial-sigma", "0")] {
        let o = score(&[
            "--activations",
            path(&fixture("activations.parquet")),
            "--out",
            path(&dir.path().join("never.parquet")),
            flag,
            value,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(flag), "{flag}: {err}");
        assert!(!dir.path().join("never.parquet").exists());
    }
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
