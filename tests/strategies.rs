//! Navigation strategies (§G): features on hand-computed geometry, the rules on textbook episodes,
//! both classifiers against the held-out third of the hand-labelled set, and `tool classify` on good
//! and bad tables (square maze and round pool).

mod common;
use common::{bin, stderr};
use mwm_pipe::analysis::classify::LabelledSet;
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::{evaluate, Method};
use mwm_pipe::analysis::strategy::{features, Rules, Strategy};
use mwm_pipe::analysis::trajectory::Episode;
use mwm_pipe::table::{Column, Table};
use std::f64::consts::PI;
use std::path::Path;
use std::process::Output;

/// An episode through `points`, heading along each move, forward actions only.
fn episode(points: &[[f64; 2]], success: bool) -> Episode {
    let n = points.len();
    let mut heading = vec![0.0; n];
    for k in 1..n {
        heading[k] = (points[k][1] - points[k - 1][1]).atan2(points[k][0] - points[k - 1][0]);
    }
    if n > 1 {
        heading[0] = heading[1];
    }
    Episode {
        episode: 0,
        x: points.iter().map(|p| p[0]).collect(),
        y: points.iter().map(|p| p[1]).collect(),
        heading,
        action: (0..n).map(|k| (k > 0).then_some(1)).collect(),
        success,
    }
}

/// Steps of 10 from `a` to `b`.
fn line(a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
    let d = (b[0] - a[0]).hypot(b[1] - a[1]);
    let n = (d / 10.0).ceil() as usize;
    (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
        })
        .collect()
}

#[test]
fn features_of_a_straight_run_and_of_a_lap_match_their_geometry() {
    // From (100, 70) due east to the goal's west edge less the 1-unit stop margin: D* = 139.
    let straight = episode(&line([100.0, 70.0], [239.0, 70.0]), true);
    let f = features(&straight);
    assert!((f.straight_distance - 139.0).abs() < 1e-9);
    assert!((f.path_length - 139.0).abs() < 1e-9);
    assert!((f.efficiency - 1.0).abs() < 1e-9);
    assert_eq!((f.forward_fraction, f.stationary_fraction), (1.0, 0.0));
    assert!(f.bearing_error < 0.05 && f.approach_fraction == 1.0);
    // A full lap of radius 120 around the centre, then into the goal: sweep ≥ 2π, a tight ring.
    let lap: Vec<[f64; 2]> = (0..=80)
        .map(|k| {
            let a = -0.3 + 2.0 * PI * f64::from(k) / 72.0;
            [150.0 + 120.0 * a.cos(), 150.0 + 120.0 * a.sin()]
        })
        .collect();
    let f = features(&episode(&lap, true));
    assert!(f.sweep > 2.0 * PI, "{}", f.sweep);
    assert!((f.ring_radius - 120.0).abs() < 1.0 && f.ring_spread < 1.0);
    assert!(f.tangential > 0.95 && f.sweep_consistency > 0.99);
    assert!(f.ring_arc > 2.0 * PI);
    // Standing still: no path, one pose repeated.
    let f = features(&episode(&[[50.0, 50.0]; 30], false));
    assert_eq!(
        (f.path_length, f.bbox_diagonal, f.stationary_fraction),
        (0.0, 0.0, 1.0)
    );
    assert_eq!(f.longest_stationary, 29.0);
}

#[test]
fn the_section_g4_rules_call_textbook_episodes_right() {
    let r = Rules::default();
    let label =
        |points: &[[f64; 2]], success| r.classify(&features(&episode(points, success))).strategy;
    assert_eq!(
        label(&line([60.0, 200.0], [239.0, 81.0]), true),
        Strategy::Direct
    );
    let lap: Vec<[f64; 2]> = (0..=90)
        .map(|k| {
            let a = 2.0 * PI * f64::from(k) / 72.0;
            [150.0 + 110.0 * a.cos(), 150.0 + 110.0 * a.sin()]
        })
        .collect();
    assert_eq!(label(&lap, false), Strategy::Circling);
    assert_eq!(label(&[[50.0, 50.0]; 203], false), Strategy::Stuck);
    // To the north-west corner first, then to the goal.
    let mut corner = line([120.0, 150.0], [20.0, 280.0]);
    corner.extend(line([20.0, 280.0], [239.0, 81.0]).into_iter().skip(1));
    assert_eq!(label(&corner, true), Strategy::CornerTest);
    // Away from the goal first, then back: a detour.
    let mut detour = line([150.0, 100.0], [150.0, 250.0]);
    detour.extend(line([150.0, 250.0], [239.0, 81.0]).into_iter().skip(1));
    assert_eq!(label(&detour, true), Strategy::Indirect);
}

#[test]
fn on_held_out_labels_the_forest_beats_the_tuned_rules() {
    let set = LabelledSet::shipped().unwrap();
    assert!(set.episodes.len() >= 300);
    for s in Strategy::ALL {
        let n = set.labels.iter().filter(|&&l| l == s).count();
        assert!(n >= 30, "{}: only {n} labelled episodes", s.label());
    }
    let held = set.held_out.iter().filter(|&&h| h).count();
    assert!(held > set.episodes.len() / 4, "a third is held out, {held}");
    let evals = evaluate(&set, &ForestParams::default()).unwrap();
    let get = |m| evals.iter().find(|e| e.method == m).unwrap();
    let (forest, rules) = (get(Method::Forest), get(Method::Rules));
    assert_eq!(forest.held_out.total(), held);
    // Measured: 91.2 % and 98.0 % (docs/strategies.md); the targets are 85 % and 95 %.
    assert!(
        forest.held_out.accuracy() >= 0.87,
        "{}",
        forest.held_out.render()
    );
    assert!(
        forest.held_out.spatial_accuracy() >= 0.94,
        "{}",
        forest.held_out.render()
    );
    assert!(forest.held_out.accuracy() > rules.held_out.accuracy());
    // The rules were tuned on the fitting part only: tuning helped there, and it carries over.
    let untuned = mwm_pipe::analysis::classify::classify_rules(&Rules::default(), &set.episodes);
    let untuned_right = untuned
        .iter()
        .zip(&set.labels)
        .zip(&set.held_out)
        .filter(|((p, l), h)| **h && p.1.strategy == **l)
        .count();
    assert!(rules.held_out.accuracy() > untuned_right as f64 / held as f64);
}

/// A valid trajectory table of two episodes: a straight success and a failure standing still.
fn good_table() -> Table {
    let mut cols = (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut push = |e: i64, pts: &[[f64; 2]], success: bool| {
        for (t, p) in pts.iter().enumerate() {
            let last = t + 1 == pts.len();
            cols.0.push(e);
            cols.1.push(t as i64);
            cols.2.push(p[0]);
            cols.3.push(p[1]);
            cols.4.push(0.0);
            cols.5.push((t > 0).then_some(1));
            cols.6
                .push((t > 0).then_some(if last && success { 1.0 } else { 0.0 }));
        }
    };
    push(0, &line([100.0, 70.0], [239.0, 70.0]), true);
    push(1, &[[40.0, 250.0]; 203], false);
    Table::new("t")
        .with("episode", Column::I64(cols.0))
        .with("t", Column::I64(cols.1))
        .with("x", Column::F64(cols.2))
        .with("y", Column::F64(cols.3))
        .with("heading", Column::F64(cols.4))
        .with("action", Column::OptI64(cols.5))
        .with("reward", Column::OptF64(cols.6))
        .with("ignored", Column::Str(vec!["x".into(); 15 + 203]))
}

fn classify(dir: &Path, t: &Table, extra: &[&str]) -> (Output, std::path::PathBuf) {
    let input = dir.join("in.parquet");
    t.write_parquet(&input).unwrap();
    let out = dir.join("out.parquet");
    let o = bin()
        .args(["tool", "classify", "--trajectories"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    (o, out)
}

#[test]
fn tool_classify_writes_one_row_per_episode() {
    let dir = tempfile::tempdir().unwrap();
    for method in ["forest", "rules"] {
        let (o, out) = classify(dir.path(), &good_table(), &["--method", method]);
        assert!(o.status.success(), "{}", stderr(&o));
        let t = Table::read_parquet(&out).unwrap();
        let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["episode", "class", "spatial", "confidence"]);
        assert_eq!(t.i64s("episode").unwrap(), &vec![0, 1]);
        assert_eq!(
            t.strs("class").unwrap(),
            &vec!["direct".to_string(), "stuck".into()],
            "{method}"
        );
        assert_eq!(t.bools("spatial").unwrap(), &vec![true, false]);
        assert!(t
            .f64s("confidence")
            .unwrap()
            .iter()
            .all(|c| (0.0..=1.0).contains(c)));
    }
}

#[test]
fn tool_classify_rejects_bad_tables_naming_the_column_or_episode_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_table();
    let without = |name: &str| {
        let mut t = good.clone();
        t.columns.retain(|(n, _)| n != name);
        t
    };
    let replaced = |name: &str, c: Column| {
        let mut t = good.clone();
        for (n, col) in &mut t.columns {
            if n == name {
                *col = c.clone();
            }
        }
        t
    };
    let n = good.num_rows();
    let mut t_col: Vec<i64> = good.i64s("t").unwrap().clone();
    t_col[15] = 7; // episode 1's start moved: it has no t = 0 and two rows at t = 7
    let mut negative: Vec<i64> = good.i64s("t").unwrap().clone();
    negative[5] = -5; // mid-episode, t = 0 still present
    let mut x: Vec<f64> = good.f64s("x").unwrap().clone();
    x[30] = f64::NAN;
    let cases: Vec<(&str, Table, &str)> = vec![
        (
            "missing column",
            without("heading"),
            "column `heading` is missing",
        ),
        (
            "wrong type",
            replaced("x", Column::Str(vec!["1".into(); n])),
            "column `x` has type string, expected float64",
        ),
        (
            "no start",
            replaced("t", Column::I64(t_col)),
            "episode 1 has no start pose",
        ),
        (
            "a negative t mid-episode (issue 29)",
            replaced("t", Column::I64(negative)),
            "episode 0: a row has t = -5: t counts the steps from the start pose at t = 0",
        ),
        (
            "NaN",
            replaced("x", Column::F64(x)),
            "column `x` is not a finite number in episode 1 at t = 15",
        ),
        (
            "empty",
            Table::new("e")
                .with("episode", Column::I64(vec![]))
                .with("t", Column::I64(vec![]))
                .with("x", Column::F64(vec![]))
                .with("y", Column::F64(vec![]))
                .with("heading", Column::F64(vec![]))
                .with("action", Column::OptI64(vec![]))
                .with("reward", Column::OptF64(vec![])),
            "the table has no rows",
        ),
        (
            "null action",
            replaced("action", Column::OptI64(vec![None; n])),
            "column `action` is null in episode 0 at t = 1",
        ),
    ];
    for (what, table, message) in cases {
        let out = dir.path().join("out.parquet");
        std::fs::write(&out, b"earlier result").unwrap();
        let (o, out) = classify(dir.path(), &table, &[]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{what}: invalid input exits 2: {}",
            stderr(&o)
        );
        assert!(stderr(&o).contains(message), "{what}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("in.parquet"),
            "{what}: names the file: {}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read(&out).unwrap(),
            b"earlier result",
            "{what}: output untouched"
        );
    }
}

#[test]
fn tool_classify_calls_animal_tracks_in_a_round_pool() {
    let dir = tempfile::tempdir().unwrap();
    // Pool of radius 60 at (80, 80), platform of radius 5 at (110, 80): a straight swim to it, and
    // a swim along the wall all the way round.
    let mut cols = (vec![], vec![], vec![], vec![]);
    for k in 0..=10 {
        cols.0.push(0i64);
        cols.1.push(k as i64);
        cols.2.push(40.0 + 7.0 * f64::from(k));
        cols.3.push(80.0);
    }
    for k in 0..=120 {
        let a = 2.0 * PI * f64::from(k) / 60.0;
        cols.0.push(1);
        cols.1.push(k as i64);
        cols.2.push(80.0 + 55.0 * a.cos());
        cols.3.push(80.0 + 55.0 * a.sin());
    }
    let t = Table::new("tracks")
        .with("episode", Column::I64(cols.0))
        .with("t", Column::I64(cols.1))
        .with("x", Column::F64(cols.2))
        .with("y", Column::F64(cols.3));
    let (o, out) = classify(dir.path(), &t, &POOL);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = Table::read_parquet(&out).unwrap();
    assert_eq!(
        r.strs("animal_strategy").unwrap(),
        &vec!["direct_path".to_string(), "thigmotaxis".into()]
    );
    assert_eq!(
        r.strs("class").unwrap(),
        &vec!["direct".to_string(), "circling".into()]
    );
    assert_eq!(r.bools("spatial").unwrap(), &vec![true, false]);
    // Without the pool's geometry, a clear error.
    let (o, _) = classify(dir.path(), &t, &["--arena", "circle"]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("--center"), "{}", stderr(&o));
}

/// Tracks as a tracker exports them, in the pool of `tool_classify_calls_animal_tracks_in_a_round_pool`
/// (radius 60 at (80, 80), platform of radius 5 at (110, 80)), sampled at 25 Hz with a `time` column:
/// episode 0 a straight swim to the platform with 13 samples lost mid-swim (x and y null), episode 1
/// the same swim losing its first 3 samples (the release) and with one timestamp repeated, episode 2
/// back and forth along a chord far from the platform that fits no rule.
fn exported_tracks() -> Table {
    let (mut episode, mut t) = (Vec::<i64>::new(), Vec::<i64>::new());
    let (mut x, mut y, mut times) = (vec![], vec![], vec![]);
    let mut push = |e: i64, k: i64, p: Option<(f64, f64)>, time: f64| {
        episode.push(e);
        t.push(k);
        x.push(p.map(|p| p.0));
        y.push(p.map(|p| p.1));
        times.push(Some(time));
    };
    for k in 0..=40 {
        let p = (40.0 + 1.75 * k as f64, 80.0 + 0.3 * (k as f64 * 1.7).sin());
        push(0, k, (!(15..28).contains(&k)).then_some(p), k as f64 / 25.0);
        // Episode 1 repeats the time of t = 19 at t = 20.
        let time = if k == 20 {
            19.0 / 25.0
        } else {
            k as f64 / 25.0
        };
        push(1, k, (k >= 3).then_some(p), time);
    }
    for k in 0..=200 {
        let u = (k % 100) as f64 / 100.0;
        let x = if k % 200 < 100 {
            60.0 + 20.0 * u
        } else {
            80.0 - 20.0 * u
        };
        push(2, k, Some((x, 38.0)), k as f64 / 25.0);
    }
    Table::new("tracks")
        .with("episode", Column::I64(episode))
        .with("t", Column::I64(t))
        .with("x", Column::OptF64(x))
        .with("y", Column::OptF64(y))
        .with("time", Column::OptF64(times))
}

const POOL: [&str; 8] = [
    "--arena",
    "circle",
    "--center",
    "80,80",
    "--radius",
    "60",
    "--platform",
    "110,80,5",
];

#[test]
fn animal_tracks_with_gaps_are_classified_by_the_missing_policy() {
    let dir = tempfile::tempdir().unwrap();
    let t = exported_tracks();
    for (policy, dropped, interpolated) in [("drop", 16, 0), ("interpolate", 3, 13)] {
        let mut args = POOL.to_vec();
        args.extend(["--missing", policy]);
        let (o, out) = classify(dir.path(), &t, &args);
        assert!(o.status.success(), "{policy}: {}", stderr(&o));
        let note = stderr(&o);
        assert!(
            note.contains(&format!(
                "{dropped} samples without a position dropped, {interpolated} interpolated, 1 with a missing or repeated time dropped, in 2 of 3 tracks"
            )),
            "{policy}: {note}"
        );
        let r = Table::read_parquet(&out).unwrap();
        assert_eq!(
            r.strs("animal_strategy").unwrap(),
            &vec![
                "direct_path".to_string(),
                "direct_path".into(),
                "unknown".into()
            ],
            "{policy}"
        );
        assert_eq!(r.strs("class").unwrap()[2], "unknown");
        assert!(!r.bools("spatial").unwrap()[2]);
        assert_eq!(r.f64s("confidence").unwrap()[2], 0.0);
        assert_eq!(r.meta("missing.policy"), Some(policy));
        assert_eq!(
            r.meta("missing.dropped"),
            Some(dropped.to_string().as_str())
        );
        assert_eq!(
            r.meta("missing.interpolated"),
            Some(interpolated.to_string().as_str())
        );
        assert_eq!(r.meta("missing.untimed"), Some("1"));
    }
    // error: the first gap is named, and nothing is written.
    let out = dir.path().join("strict.parquet");
    let input = dir.path().join("in.parquet");
    let o = bin()
        .args(["tool", "classify", "--trajectories"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .args(POOL)
        .args(["--missing", "error"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("column `x` is null in episode 0 at t = 15"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let mut args = POOL.to_vec();
    args.extend(["--missing", "fill"]);
    let (o, _) = classify(dir.path(), &t, &args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("drop, interpolate or error"),
        "{}",
        stderr(&o)
    );
}
