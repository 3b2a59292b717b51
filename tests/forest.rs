//! The random forest on synthetic problems with known answers (separable blobs, XOR, a noise
//! feature, random labels), its determinism, its Parquet round trip, and its errors.

use mwm_pipe::analysis::forest::{Forest, ForestError, ForestParams};
use mwm_pipe::maze::rng::FastRng;
use mwm_pipe::table::{Column, Table};

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut FastRng) -> f64 {
    let u = 1.0 - rng.next_f64();
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Two unit-variance Gaussian blobs in `features` dimensions, centres 3 apart along every axis of
/// the first two, so the Bayes error is tiny.
fn blobs(n: usize, features: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut rng = FastRng::new(seed);
    let y: Vec<usize> = (0..n).map(|i| i % 2).collect();
    let x = y
        .iter()
        .map(|&c| {
            (0..features)
                .map(|f| normal(&mut rng) + if f < 2 { 3.0 * c as f64 } else { 0.0 })
                .collect()
        })
        .collect();
    (x, y)
}

/// XOR of the signs of two uniform features on [−1, 1]: no single axis-aligned (or linear) split
/// separates it; plus two noise features.
fn xor(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut rng = FastRng::new(seed);
    let x: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..4).map(|_| 2.0 * rng.next_f64() - 1.0).collect())
        .collect();
    let y = x
        .iter()
        .map(|r| usize::from((r[0] > 0.0) != (r[1] > 0.0)))
        .collect();
    (x, y)
}

fn accuracy(forest: &Forest, x: &[Vec<f64>], y: &[usize]) -> f64 {
    let correct = x
        .iter()
        .zip(y)
        .filter(|(r, &c)| forest.predict(r) == c)
        .count();
    correct as f64 / y.len() as f64
}

fn params(trees: usize, seed: u64) -> ForestParams {
    ForestParams {
        trees,
        seed,
        ..ForestParams::default()
    }
}

#[test]
fn two_gaussian_blobs_are_classified_on_held_out_rows() {
    let (x, y) = blobs(400, 10, 1);
    let (tx, ty) = blobs(1000, 10, 2);
    let forest = Forest::fit(&x, &y, 2, &params(100, 3)).unwrap();
    let acc = accuracy(&forest, &tx, &ty);
    assert!(acc >= 0.95, "held-out accuracy {acc}");
    let oob = forest.oob_accuracy().unwrap();
    assert!(oob >= 0.9, "out-of-bag accuracy {oob}");
    for row in &tx[..50] {
        let p = forest.predict_proba(row);
        assert_eq!(p.len(), 2);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
    }
}

#[test]
fn xor_needs_two_levels_and_gets_them() {
    let (x, y) = xor(800, 4);
    let (tx, ty) = xor(1000, 5);
    let forest = Forest::fit(&x, &y, 2, &params(100, 6)).unwrap();
    let acc = accuracy(&forest, &tx, &ty);
    assert!(acc >= 0.95, "held-out accuracy {acc}");
    // A single stump on either feature scores about 50 %: the forest's depth is doing the work.
    let stumps = ForestParams {
        max_depth: 1,
        ..params(100, 6)
    };
    let stump = Forest::fit(&x, &y, 2, &stumps).unwrap();
    let acc = accuracy(&stump, &tx, &ty);
    assert!(acc < 0.7, "depth-1 accuracy {acc}");
}

#[test]
fn a_noise_feature_gets_little_importance_and_the_importances_sum_to_one() {
    let mut rng = FastRng::new(7);
    let y: Vec<usize> = (0..600).map(|i| i % 3).collect();
    let x: Vec<Vec<f64>> = y
        .iter()
        .map(|&c| vec![c as f64 + 0.5 * normal(&mut rng), normal(&mut rng)])
        .collect();
    let forest = Forest::fit(&x, &y, 3, &params(50, 8)).unwrap();
    let imp = forest.importances();
    assert_eq!(imp.len(), 2);
    assert!((imp.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{imp:?}");
    assert!(imp[0] > 3.0 * imp[1], "informative vs noise: {imp:?}");
}

#[test]
fn out_of_bag_accuracy_on_random_labels_is_near_chance() {
    // In-bag rows would score ~100 % (deep trees memorise them); left-out rows cannot beat chance.
    let mut rng = FastRng::new(9);
    let x: Vec<Vec<f64>> = (0..500)
        .map(|_| (0..8).map(|_| rng.next_f64()).collect())
        .collect();
    let y: Vec<usize> = (0..500).map(|_| rng.below(5) as usize).collect();
    let forest = Forest::fit(&x, &y, 5, &params(60, 10)).unwrap();
    assert!(
        accuracy(&forest, &x, &y) > 0.9,
        "memorises the training rows"
    );
    let oob = forest.oob_accuracy().unwrap();
    assert!(oob < 0.35, "out-of-bag accuracy {oob} on 5 random classes");
}

#[test]
fn the_seed_alone_decides_the_forest_whatever_the_threads() {
    let (x, y) = blobs(300, 12, 11);
    let (tx, _) = blobs(200, 12, 12);
    let a = Forest::fit(&x, &y, 2, &params(40, 13)).unwrap();
    let b = Forest::fit(&x, &y, 2, &params(40, 13)).unwrap();
    let threaded = Forest::fit_with_threads(&x, &y, 2, &params(40, 13), 3).unwrap();
    let other = Forest::fit(&x, &y, 2, &params(40, 14)).unwrap();
    let bits = |f: &Forest| -> Vec<u64> {
        tx.iter()
            .flat_map(|r| f.predict_proba(r))
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&a), bits(&threaded));
    assert_eq!(
        a, threaded,
        "same trees, out-of-bag accuracy and importances"
    );
    assert_ne!(a.to_table("f"), other.to_table("f"));
    assert_ne!(bits(&a), bits(&other), "another seed, other probabilities");
}

#[test]
fn predicting_many_rows_at_once_gives_the_same_bits_as_one_at_a_time() {
    // 2,500 rows: two full blocks of 1,024 and a short one; NaN and infinite values included.
    let (x, y) = blobs(300, 5, 22);
    let (mut tx, _) = blobs(2500, 5, 23);
    tx[5][1] = f64::NAN;
    tx[1500] = vec![f64::NAN; 5];
    tx[2000][0] = f64::INFINITY;
    tx[2001][3] = f64::NEG_INFINITY;
    let y: Vec<usize> = y
        .iter()
        .zip(&x)
        .map(|(&c, r)| c + usize::from(r[4] > 0.5))
        .collect();
    let forest = Forest::fit(&x, &y, 3, &params(25, 24)).unwrap();
    let many = forest.predict_proba_many(&tx);
    assert_eq!(many.len(), tx.len());
    for (row, p) in tx.iter().zip(&many) {
        let one = forest.predict_proba(row);
        assert_eq!(
            one.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            p.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    let one_by_one: Vec<usize> = tx.iter().map(|r| forest.predict(r)).collect();
    assert_eq!(forest.predict_many(&tx), one_by_one);
    assert!(forest.predict_many(&[]).is_empty());
}

#[test]
fn a_parquet_round_trip_keeps_every_prediction() {
    let (x, y) = blobs(300, 6, 15);
    let y: Vec<usize> = y
        .iter()
        .zip(&x)
        .map(|(&c, r)| c + 2 * usize::from(r[3] > 0.0))
        .collect();
    let (tx, _) = blobs(300, 6, 16);
    let p = ForestParams {
        features_per_split: Some(3),
        min_samples_leaf: 2,
        ..params(30, 17)
    };
    let forest = Forest::fit(&x, &y, 4, &p).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("forest.parquet");
    forest.to_table("forest").write_parquet(&path).unwrap();
    let back = Forest::from_table(&Table::read_parquet(&path).unwrap()).unwrap();
    for row in &tx {
        let (a, b) = (forest.predict_proba(row), back.predict_proba(row));
        assert_eq!(
            a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    assert_eq!(back.params(), &p);
    assert_eq!(back.oob_accuracy(), forest.oob_accuracy());
    assert_eq!(back.importances(), forest.importances());
    let count = |c: usize| y.iter().filter(|&&l| l == c).count() as f64 / y.len() as f64;
    let shares: Vec<f64> = (0..4).map(count).collect();
    assert!(shares.iter().all(|&s| s > 0.0 && s < 0.5), "{shares:?}");
    assert_eq!(forest.class_shares(), &shares[..]);
    assert_eq!(back, forest);
}

/// A fitted forest's table with one column replaced by `edit` of it.
fn edited(column: &str, edit: impl FnOnce(&mut Column)) -> Table {
    let (x, y) = blobs(100, 4, 18);
    let mut table = Forest::fit(&x, &y, 2, &params(3, 19))
        .unwrap()
        .to_table("model");
    let (_, c) = table.columns.iter_mut().find(|(n, _)| n == column).unwrap();
    edit(c);
    table
}

fn from_table_error(table: &Table) -> String {
    Forest::from_table(table).unwrap_err().to_string()
}

#[test]
fn a_corrupted_table_is_an_error_naming_the_tree_and_node() {
    // Row 0 is tree 0's root, a split (blobs this far apart always split).
    let e = from_table_error(&edited("left", |c| {
        if let Column::I64(v) = c {
            v[0] = 10_000;
        }
    }));
    assert!(
        e.starts_with("model: tree 0, node 0: left child 10000"),
        "{e}"
    );
    let e = from_table_error(&edited("right", |c| {
        if let Column::I64(v) = c {
            v[0] = 0;
        }
    }));
    assert!(
        e.starts_with("model: tree 0, node 0: right child 0 is not after"),
        "{e}"
    );
    let e = from_table_error(&edited("feature", |c| {
        if let Column::I64(v) = c {
            v[0] = 4;
        }
    }));
    assert!(
        e.contains("tree 0, node 0: feature 4 is not below n_features = 4"),
        "{e}"
    );

    // The last row is the last tree's last node, a leaf.
    let table = edited("proba", |c| {
        if let Column::ListF64(v) = c {
            if let Some(last) = v.last_mut() {
                last.push(0.0);
            }
        }
    });
    let last = table.u32s("node").unwrap().last().copied().unwrap();
    let e = from_table_error(&table);
    assert_eq!(
        e,
        format!("model: tree 2, node {last}: leaf has 3 class probabilities, n_classes is 2")
    );

    let e = from_table_error(&edited("tree", |c| {
        if let Column::U32(v) = c {
            v.iter_mut().for_each(|t| *t = u32::from(*t == 1));
        }
    }));
    assert!(e.contains("out of order"), "{e}");

    let mut table = edited("tree", |_| {});
    table.metadata.retain(|(k, _)| k != "forest.n_classes");
    assert_eq!(
        from_table_error(&table),
        "model: metadata `forest.n_classes`: is missing"
    );

    let mut table = edited("tree", |_| {});
    for (k, v) in table.metadata.iter_mut() {
        if k == "forest.class_shares" {
            *v = "0.7,0.7".into();
        }
    }
    assert!(
        from_table_error(&table).starts_with(
            "model: metadata `forest.class_shares`: expected 2 values in [0, 1] summing to 1, \
             found 2 summing to 1.4"
        ),
        "{}",
        from_table_error(&table)
    );
}

#[test]
fn fitting_rejects_bad_data_naming_the_row_and_feature() {
    let (mut x, y) = blobs(50, 3, 20);
    let p = params(5, 21);
    x[17][2] = f64::NAN;
    let e = Forest::fit(&x, &y, 2, &p).unwrap_err();
    assert!(
        matches!(
            e,
            ForestError::NonFinite {
                row: 17,
                feature: 2,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(e.to_string(), "row 17, feature 2: value NaN is not finite");
    x[17][2] = 0.0;
    x[30].pop();
    let e = Forest::fit(&x, &y, 2, &p).unwrap_err().to_string();
    assert_eq!(e, "row 30 has 2 features, row 0 has 3");
    x[30].push(1.0);
    let mut bad = y.clone();
    bad[4] = 2;
    let e = Forest::fit(&x, &bad, 2, &p).unwrap_err().to_string();
    assert_eq!(e, "row 4: label 2 is not below n_classes = 2");
    assert!(matches!(
        Forest::fit(&[], &[], 2, &p),
        Err(ForestError::NoRows)
    ));
    assert!(matches!(
        Forest::fit(&x, &y[1..], 2, &p),
        Err(ForestError::LabelCount { .. })
    ));
    let too_many = ForestParams {
        features_per_split: Some(4),
        ..p
    };
    let e = Forest::fit(&x, &y, 2, &too_many).unwrap_err().to_string();
    assert_eq!(
        e,
        "features_per_split = 4: must be between 1 and the 3 features"
    );
}
