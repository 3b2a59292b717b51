//! The analysis stages end to end through the CLI on tiny agents: representation-score and
//! gradient-cosine on two checkpoints of a categorical-task and a reward-task agent, and
//! compare-to-biology on a synthetic reference table and synthetic animal tracks (the path from
//! raw tracking data to Fig. 16's fractions).

mod common;
use common::mwm;
use mwm_pipe::table::{Column, Table};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Every instance folder of a stage kind in the store, and one of its tables from each.
fn tables(dir: &Path, kind: &str, table: &str) -> Vec<Table> {
    let root = dir.join("data/store").join(kind);
    let Ok(entries) = std::fs::read_dir(&root) else {
        return Vec::new();
    };
    let mut out: Vec<(PathBuf, Table)> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.join(format!("{table}.parquet")).is_file())
        .map(|p| {
            let t = Table::read_parquet(&p.join(format!("{table}.parquet"))).unwrap();
            (p, t)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out.into_iter().map(|(_, t)| t).collect()
}

/// Tracks of a round pool (centre 0,0, radius 100, platform at 30,30 radius 8): early trials swim
/// along the wall, late trials swim straight to the platform.
fn write_tracks(path: &Path) {
    let (mut src, mut sp, mut ph, mut ep, mut t, mut x, mut y) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut push = |e: i64, phase: &str, pts: Vec<(f64, f64)>| {
        for (k, (a, b)) in pts.into_iter().enumerate() {
            src.push("synthetic".to_string());
            sp.push("mouse".to_string());
            ph.push(phase.to_string());
            ep.push(e);
            t.push(k as i64);
            x.push(a);
            y.push(b);
        }
    };
    for e in 0..6 {
        let a0 = e as f64;
        let wall = (0..240)
            .map(|k| {
                let a = a0 + k as f64 * 0.05;
                (90.0 * a.cos(), 90.0 * a.sin())
            })
            .collect();
        push(e, "early", wall);
        let start = (80.0 * (PI + a0).cos(), 80.0 * (PI + a0).sin());
        let direct = (0..=30)
            .map(|k| {
                let f = k as f64 / 30.0;
                (
                    start.0 + f * (30.0 - start.0),
                    start.1 + f * (30.0 - start.1),
                )
            })
            .collect();
        push(100 + e, "late", direct);
    }
    Table::new("tracks")
        .with("source", Column::Str(src))
        .with("species", Column::Str(sp))
        .with("phase", Column::Str(ph))
        .with("episode", Column::I64(ep))
        .with("t", Column::I64(t))
        .with("x", Column::F64(x))
        .with("y", Column::F64(y))
        .write_parquet(path)
        .unwrap();
}

const REFERENCE: &str = "source,species,phase,strategy,fraction,n,citation,how
synthetic_mice,mouse,early,thigmotaxis,0.6,10,\"Synthetic, for tests\",made up
synthetic_mice,mouse,early,chaining,0.3,10,\"Synthetic, for tests\",made up
synthetic_mice,mouse,early,direct_path,0.1,10,\"Synthetic, for tests\",made up
synthetic_mice,mouse,late,focal_search,0.7,10,\"Synthetic, for tests\",made up
synthetic_mice,mouse,late,scanning,0.3,10,\"Synthetic, for tests\",made up
";

fn pipeline(dir: &Path, reference: &Path, tracks: &Path) -> PathBuf {
    let yaml = format!(
        "name: analyses
matrix:
  aux: [faced_wall, explore_bonus]
defaults:
  train: {{variant: 4_wall_colors, batch_size: 1600, total_steps: 33600}}
stages:
  train:
    kind: train
    foreach: [aux]
    params:
      seed: 0
      aux: ${{aux}}
  checkpoints: {{kind: checkpoint, foreach: [aux], inputs: [train], params: {{updates: [0, 20]}}}}
  representation: {{kind: representation-score, foreach: [aux], inputs: [checkpoints]}}
  gradients:
    kind: gradient-cosine
    foreach: [aux]
    inputs: [checkpoints]
    params: {{warmup_batches: 2, batches: 3, reference_batches: 2, reference_steps: 32}}
  report: {{kind: report, inputs: [representation]}}
  biology:
    kind: compare-to-biology
    params:
      reference: {}
      tracks: [{}]
      pool_center: [0, 0]
      pool_radius: 100
      platform: [30, 30, 8]
",
        reference.display(),
        tracks.display()
    );
    let path = dir.join("analyses.yaml");
    std::fs::write(&path, yaml).unwrap();
    path
}

#[test]
fn analysis_stages_score_tiny_agents_and_compare_synthetic_animals() {
    let dir = tempfile::tempdir().unwrap();
    let (reference, tracks) = (
        dir.path().join("fractions.csv"),
        dir.path().join("tracks.parquet"),
    );
    std::fs::write(&reference, REFERENCE).unwrap();
    write_tracks(&tracks);
    let file = pipeline(dir.path(), &reference, &tracks);
    let o = mwm(dir.path(), &["run", file.to_str().unwrap(), "-j", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Representation: 2 checkpoints × 16 units, maps of 900 + 100 values each, scores in range.
    let scores = tables(dir.path(), "representation-score", "scores");
    assert_eq!(scores.len(), 2);
    for s in &scores {
        assert_eq!(s.num_rows(), 2 * 16);
        for col in ["spatial_score", "direction_score", "mvl"] {
            let v = s.f64s(col).unwrap();
            assert!(v.iter().all(|x| (0.0..=1.6).contains(x)), "{col}: {v:?}");
        }
    }
    let maps = tables(dir.path(), "representation-score", "maps");
    assert_eq!(maps[0].num_rows(), 2 * 16 * 1000);
    // The report summarises them per condition and checkpoint: 2 conditions × 2 checkpoints, one
    // agent each, means equal to the agents' own unit means.
    let summary = &tables(dir.path(), "report", "representation_scores")[0];
    assert_eq!(summary.num_rows(), 4);
    assert!(summary.u64s("agents").unwrap().iter().all(|&a| a == 1));
    let agent_means: Vec<f64> = tables(dir.path(), "representation-score", "agent")
        .iter()
        .flat_map(|t| t.f64s("spatial_score").unwrap().clone())
        .collect();
    for m in summary.f64s("spatial_mean").unwrap() {
        assert!(agent_means.iter().any(|a| (a - m).abs() < 1e-12), "{m}");
    }

    // Gradients: 3 cosines per checkpoint, in [−1, 1]; the reward task counts goal rewards.
    let cos = tables(dir.path(), "gradient-cosine", "cosines");
    assert_eq!(cos.len(), 2);
    for c in &cos {
        assert_eq!(c.num_rows(), 2 * 3);
        assert!(c
            .f64s("cosine")
            .unwrap()
            .iter()
            .all(|x| x.abs() <= 1.0 + 1e-9));
        let task = &c.strs("task").unwrap()[0];
        let goals = c.opt_i64s("goal_rewards").unwrap();
        assert_eq!(
            goals.iter().all(Option::is_some),
            task == "explore_bonus",
            "{task}"
        );
    }
    let summary = tables(dir.path(), "gradient-cosine", "summary");
    let pooled = summary[0]
        .opt_i64s("update")
        .unwrap()
        .iter()
        .position(Option::is_none);
    assert_eq!(summary[0].u64s("n").unwrap()[pooled.unwrap()], 6);

    // Biology: the reference's spatial sums (chaining counts as spatial, as the paper) and the
    // tracks: wall swimming early is non-spatial, straight swims late are spatial.
    let f = &tables(dir.path(), "compare-to-biology", "fractions")[0];
    let rows: Vec<(String, String, f64)> = (0..f.num_rows())
        .map(|r| {
            (
                f.strs("source").unwrap()[r].clone(),
                f.strs("phase").unwrap()[r].clone(),
                f.f64s("spatial_fraction").unwrap()[r],
            )
        })
        .collect();
    let get = |s: &str, p: &str| rows.iter().find(|r| r.0 == s && r.1 == p).map(|r| r.2);
    assert!(
        (get("synthetic_mice", "early").unwrap() - 0.4).abs() < 1e-12,
        "{rows:?}"
    );
    assert!(
        (get("synthetic_mice", "late").unwrap() - 0.7).abs() < 1e-12,
        "{rows:?}"
    );
    assert_eq!(get("synthetic", "early"), Some(0.0), "{rows:?}");
    assert_eq!(get("synthetic", "late"), Some(1.0), "{rows:?}");

    // A reference table whose fractions do not sum to 1: refused naming the file and line, and
    // nothing new is written.
    std::fs::write(&reference, REFERENCE.replace("0.3,10", "0.2,10")).unwrap();
    let before = tables(dir.path(), "compare-to-biology", "fractions").len();
    let o = mwm(dir.path(), &["run", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("fractions.csv:2") && err.contains("sum to 0.900, not 1"),
        "{err}"
    );
    assert_eq!(
        tables(dir.path(), "compare-to-biology", "fractions").len(),
        before
    );
}
