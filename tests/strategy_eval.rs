//! `tool strategy-eval --group agent|condition`: leave-one-group-out folds (no agent on both sides,
//! every episode held out once), confusion-matrix arithmetic on a hand-checked case, and the printed
//! accuracies against those recomputed from the printed pooled confusion matrix.

mod common;
use common::bin;
use mwm_pipe::analysis::classify::Confusion;
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::analysis::model::{cross_validate, group_folds, Grouping};
use mwm_pipe::analysis::strategy::Strategy;
use mwm_pipe::table::Table;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn small() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/labels-small")
}

fn eval(labels: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["tool", "strategy-eval", "--labels"])
        .arg(labels)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn condition_keys_drop_only_a_trailing_seed() {
    let c = |s: &str| Grouping::Condition.key(s);
    assert_eq!(c("north_poster/none/seed=2"), "north_poster/none");
    assert_eq!(
        c("2_symmetric_wall_colors/faced_wall/seed=10"),
        "2_symmetric_wall_colors/faced_wall"
    );
    assert_eq!(c("runs/a.parquet"), "runs/a.parquet");
    assert_eq!(c("a/seed=1/b"), "a/seed=1/b");
    assert_eq!(
        Grouping::Agent.key("north_poster/none/seed=2"),
        "north_poster/none/seed=2"
    );
}

#[test]
fn folds_hold_out_whole_groups_and_every_episode_once() {
    let set = mwm_pipe::readers::read_labelled_set(&small()).unwrap();
    for g in [Grouping::Agent, Grouping::Condition] {
        let groups: Vec<String> = set.sources.iter().map(|s| g.key(s)).collect();
        // Independent count of the distinct groups and their sizes.
        let mut sizes: BTreeMap<&str, usize> = BTreeMap::new();
        for s in &groups {
            *sizes.entry(s).or_default() += 1;
        }
        let folds = group_folds(&groups);
        assert_eq!(folds.len(), sizes.len(), "{}", g.name());
        assert!(folds.len() >= 3, "the fixture has several {}s", g.name());
        let mut held = vec![0usize; groups.len()];
        for (name, idx) in &folds {
            assert_eq!(idx.len(), sizes[name.as_str()], "{name}");
            for &k in idx {
                held[k] += 1;
                assert_eq!(&groups[k], name);
            }
            // The fitting part is every other episode: none of it from the held-out group.
            let fitting = (0..groups.len()).filter(|k| !idx.contains(k));
            assert!(fitting.clone().all(|k| &groups[k] != name), "{name}");
            assert_eq!(fitting.count() + idx.len(), groups.len());
        }
        assert!(held.iter().all(|&h| h == 1), "{held:?}");
    }
    // The cross-validation predicts each episode once, in the fold of its own agent.
    let groups: Vec<String> = set.sources.clone();
    let cvs = cross_validate(
        &set,
        &groups,
        &ForestParams {
            trees: 10,
            ..ForestParams::default()
        },
        2,
    )
    .unwrap();
    for cv in &cvs {
        let mut seen = vec![0usize; groups.len()];
        for f in &cv.folds {
            for &(k, _) in &f.predictions {
                seen[k] += 1;
                assert_eq!(groups[k], f.group);
            }
        }
        assert!(
            seen.iter().all(|&s| s == 1),
            "{}: {seen:?}",
            cv.method.name()
        );
        assert_eq!(cv.pooled(&set.labels, |_| true).total(), set.episodes.len());
    }
}

#[test]
fn folds_do_not_depend_on_the_number_of_threads() {
    let set = mwm_pipe::readers::read_labelled_set(&small()).unwrap();
    let params = ForestParams {
        trees: 10,
        ..ForestParams::default()
    };
    let run = |threads| {
        cross_validate(&set, &set.sources, &params, threads)
            .unwrap()
            .iter()
            .map(|cv| {
                cv.folds
                    .iter()
                    .map(|f| f.predictions.clone())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_hand_checked_confusion_matrix() {
    use Strategy::*;
    // truth → predicted; counted by hand: 5 of 10 on the diagonal (2 direct, 1 each of indirect,
    // circling, stuck); the spatial side is wrong only for (Indirect → Circling) and (Stuck →
    // Direct): 8 of 10.
    let pairs = [
        (Direct, Direct),
        (Direct, Direct),
        (Direct, Indirect),
        (Indirect, Indirect),
        (Indirect, Circling),
        (CornerTest, Indirect),
        (Circling, Circling),
        (Circling, Stuck),
        (Stuck, Stuck),
        (Stuck, Direct),
    ];
    let mut c = Confusion::default();
    for (t, p) in pairs {
        c.add(t, p);
    }
    assert_eq!(c.total(), 10);
    assert_eq!(c.accuracy(), 0.5);
    assert_eq!(c.spatial_accuracy(), 0.8);
    assert_eq!(c.recall(Direct), 2.0 / 3.0);
    assert_eq!(c.recall(Indirect), 0.5);
    assert_eq!(c.recall(CornerTest), 0.0);
    assert_eq!(c.recall(Circling), 0.5);
    assert_eq!(c.recall(Stuck), 0.5);
    // Rows = truth spatial / non-spatial: spatial 6 (5 right), non-spatial 4 (3 right).
    assert_eq!(c.spatial(), [[5, 1], [1, 3]]);
    assert_eq!(c.counts[0], [2, 1, 0, 0, 0]);
    assert_eq!(c.counts[2], [0, 1, 0, 0, 0]);
    assert!(Confusion::default().recall(Direct).is_nan());
    // Pooling two halves gives the whole.
    let (mut a, mut b) = (Confusion::default(), Confusion::default());
    for (k, (t, p)) in pairs.into_iter().enumerate() {
        if k % 2 == 0 {
            a.add(t, p)
        } else {
            b.add(t, p)
        }
    }
    a.merge(&b);
    assert_eq!(a, c);
}

/// The rows of the 5-class matrix printed after `header` (rows = truth, columns = predicted).
fn printed_matrix(lines: &[&str], from: usize) -> [[usize; 5]; 5] {
    let header = (from..lines.len())
        .find(|&i| lines[i].trim_start().starts_with("truth \\ →") && lines[i].contains("direct"))
        .unwrap();
    let mut m = [[0usize; 5]; 5];
    for (r, row) in m.iter_mut().enumerate() {
        let cells: Vec<usize> = lines[header + 1 + r]
            .split('|')
            .nth(1)
            .unwrap()
            .split_whitespace()
            .map(|c| c.parse().unwrap())
            .collect();
        row.copy_from_slice(&cells);
    }
    m
}

/// The two percentages after `5-class` and `spatial` in a printed line.
fn printed_pair(line: &str) -> (f64, f64) {
    let after = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap() + key.len()..];
        rest.trim_start()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    (after("5-class"), after("spatial"))
}

#[test]
fn printed_pooled_accuracies_equal_the_printed_pooled_matrix() {
    for group in ["agent", "condition"] {
        let o = eval(&small(), &["--group", group]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let mut methods = 0;
        for (i, line) in lines.iter().enumerate() {
            if !line.trim_start().starts_with("pooled over folds") {
                continue;
            }
            methods += 1;
            let m = printed_matrix(&lines, i);
            let total: usize = m.iter().flatten().sum();
            assert_eq!(total, 50, "{group}: every labelled episode once");
            let right: usize = (0..5).map(|k| m[k][k]).sum();
            let spatial = |k: usize| k < 3;
            let side_right: usize = (0..5)
                .flat_map(|t| (0..5).map(move |p| (t, p)))
                .filter(|&(t, p)| spatial(t) == spatial(p))
                .map(|(t, p)| m[t][p])
                .sum();
            let (acc, sacc) = printed_pair(line);
            assert!(
                (acc - (100.0 * right as f64 / total as f64)).abs() < 0.051,
                "{line}"
            );
            assert!(
                (sacc - (100.0 * side_right as f64 / total as f64)).abs() < 0.051,
                "{line}"
            );
        }
        assert_eq!(methods, 2, "{text}");
    }
}

#[test]
fn json_folds_sum_to_the_pooled_matrix_and_its_accuracies() {
    let o = eval(&small(), &["--group", "agent", "--json", "--errors"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["split"], "agent");
    let n_folds = v["folds"].as_u64().unwrap() as usize;
    let matrix = |m: &Value| -> Vec<Vec<u64>> {
        m.as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_u64().unwrap())
                    .collect()
            })
            .collect()
    };
    for method in v["methods"].as_array().unwrap() {
        let folds = method["folds"].as_array().unwrap();
        assert_eq!(folds.len(), n_folds);
        let mut sum = vec![vec![0u64; 5]; 5];
        let mut accs = Vec::new();
        for f in folds {
            let m = matrix(&f["confusion"]);
            let total: u64 = m.iter().flatten().sum();
            assert_eq!(f["episodes"].as_u64().unwrap(), total);
            let right: u64 = (0..5).map(|k| m[k][k]).sum();
            let acc = f["accuracy"].as_f64().unwrap();
            assert!((acc - right as f64 / total as f64).abs() < 1e-12);
            accs.push(acc);
            for (s, r) in sum.iter_mut().flatten().zip(m.iter().flatten()) {
                *s += r;
            }
        }
        let pooled = &method["pooled"];
        assert_eq!(matrix(&pooled["confusion"]), sum);
        let total: u64 = sum.iter().flatten().sum();
        assert_eq!(total, 50);
        let right: u64 = (0..5).map(|k| sum[k][k]).sum();
        assert!((pooled["accuracy"].as_f64().unwrap() - right as f64 / total as f64).abs() < 1e-12);
        for (k, s) in [
            "direct",
            "uncertain_direct",
            "corner_test",
            "circling",
            "stuck",
        ]
        .iter()
        .enumerate()
        {
            let row: u64 = sum[k].iter().sum();
            let r = pooled["recall"][s].as_f64().unwrap();
            assert!((r - sum[k][k] as f64 / row as f64).abs() < 1e-12, "{s}");
        }
        let mean = accs.iter().sum::<f64>() / accs.len() as f64;
        let min = accs.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((method["fold_accuracy"]["mean"].as_f64().unwrap() - mean).abs() < 1e-12);
        assert_eq!(method["fold_accuracy"]["min"].as_f64().unwrap(), min);
        let errors = method["errors"].as_array().unwrap();
        assert_eq!(errors.len() as u64, total - right);
    }
}

#[test]
fn one_group_cannot_be_held_out() {
    let dir = tempfile::tempdir().unwrap();
    let t = Table::read_parquet(&small().join("episodes.parquet")).unwrap();
    let (ep, src, steps) = (
        t.i64s("episode").unwrap(),
        t.strs("source").unwrap(),
        t.i64s("t").unwrap(),
    );
    let first = src[0].clone();
    let mut csv = String::from("episode,class,note\n");
    let labels = std::fs::read_to_string(small().join("labels.csv")).unwrap();
    let class: BTreeMap<i64, String> = labels
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut c = l.split(',');
            Some((c.next()?.parse().ok()?, c.next()?.to_string()))
        })
        .collect();
    for r in (0..t.num_rows()).filter(|&r| steps[r] == 0 && src[r] == first) {
        csv.push_str(&format!("{},{},\n", ep[r], class[&ep[r]]));
    }
    std::fs::copy(
        small().join("episodes.parquet"),
        dir.path().join("episodes.parquet"),
    )
    .unwrap();
    std::fs::write(dir.path().join("labels.csv"), csv).unwrap();
    let o = eval(dir.path(), &["--group", "agent"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--group agent: the labelled set holds 1 agent(s)"),
        "{err}"
    );
}

/// The recall the strategy figures print after each class name is the shipped set's
/// leave-one-agent-out recall of the default forest, refitted here (about ten seconds).
#[test]
fn the_figures_recall_on_unseen_agents_is_the_shipped_sets_leave_one_agent_out() {
    use mwm_pipe::analysis::classify::LabelledSet;
    use mwm_pipe::analysis::model::Method;
    use mwm_pipe::analysis::strategy::{UNSEEN_AGENT_CALLS, UNSEEN_AGENT_RECALL};
    let set = LabelledSet::shipped().unwrap();
    let groups: Vec<String> = set.sources.iter().map(|s| Grouping::Agent.key(s)).collect();
    let cvs = cross_validate(&set, &groups, &ForestParams::default(), 2).unwrap();
    let forest = cvs.iter().find(|c| c.method == Method::Forest).unwrap();
    let c = forest.pooled(&set.labels, |_| true);
    for s in Strategy::ALL {
        let k = s.index();
        let labelled: usize = c.counts[k].iter().sum();
        assert_eq!(
            (c.counts[k][k], labelled),
            UNSEEN_AGENT_RECALL[k],
            "{s:?}: update UNSEEN_AGENT_RECALL (src/analysis/strategy.rs), the figures' versions \
             and docs/strategies.md"
        );
        let called: usize = c.counts.iter().map(|row| row[k]).sum();
        assert_eq!(
            called, UNSEEN_AGENT_CALLS[k],
            "{s:?}: update UNSEEN_AGENT_CALLS (src/analysis/strategy.rs), the findings' version \
             and docs/strategies.md"
        );
    }
    assert_eq!(
        Strategy::CornerTest.display_with_recall(),
        "Corner Test (94 %)"
    );
}
