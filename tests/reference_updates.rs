//! The PPO update and the rollout collection against the reference training code itself: updates and
//! rollouts recorded from it (tests/fixtures/golden-update) replay within 1e-5, and a changed
//! recording is reported. The control and Faced Wall recordings come from ppo_aux HEAD; the numeric
//! heads (GD, AD (N/E), TP) from training-rl-algo's trainer on the old auxiliary path the paper
//! trained them with.

mod common;
use common::bin;
use mwm_pipe::agent::replay::{recorded_revision, replay_rollouts, replay_updates, TOLERANCE};
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::Revision;
use serde_json::Value;
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/golden-update")
        .join(name)
}

fn load(name: &str) -> Value {
    let text = std::fs::read_to_string(fixture(name)).expect("fixture is part of the repository");
    serde_json::from_str(&text).expect("valid JSON")
}

const UPDATES: [&str; 5] = [
    "north_poster_control.json",
    "north_poster_faced_wall.json",
    NUMERIC[0],
    NUMERIC[1],
    NUMERIC[2],
];
/// GD (one linear head), AD (N/E) (two averaged heads), TP (the vector wrapper's target).
const NUMERIC: [&str; 3] = [
    "north_poster_goal_distance.json",
    "north_poster_angle_distance_ne.json",
    "north_poster_terminal_prediction.json",
];
const ROLLOUT: &str = "rollout_north_poster_control_20envs.json";
const ROLLOUT_TP: &str = "rollout_north_poster_terminal_prediction_100envs.json";

/// The backends this build can compute with: tch only with the `tch` feature.
const BACKENDS: &[BackendKind] = if cfg!(feature = "tch") {
    &[BackendKind::Native, BackendKind::Tch]
} else {
    &[BackendKind::Native]
};

#[test]
fn recorded_updates_replay_within_tolerance_on_every_backend() {
    for name in UPDATES {
        let doc = load(name);
        for &backend in BACKENDS {
            let replays = replay_updates(&doc, backend).unwrap();
            assert_eq!(replays.len(), 2, "{name}: updates 12 and 13");
            for r in &replays {
                assert!(r.ok(), "{name} {backend:?}: {r:?}");
                assert!(r.max_dw <= TOLERANCE, "{name}: {r:?}");
                assert!(r.max_dadam <= 1e-6, "{name}: Adam moments {r:?}");
                assert!(r.max_dloss <= 1e-4, "{name}: logged losses {r:?}");
                assert!(
                    r.max_dforward <= 1e-5,
                    "{name}: stored values/log-probs/hidden {r:?}"
                );
            }
        }
    }
}

#[test]
fn a_changed_recording_is_reported() {
    let mut doc = load(UPDATES[1]);
    let after = &mut doc["updates"][0]["params_after"]["base.auxiliary0.linear.bias"]["values"][2];
    *after = Value::from(after.as_f64().unwrap() + 1e-4);
    let r = &replay_updates(&doc, BackendKind::Native).unwrap()[0];
    assert!(!r.ok() && (r.max_dw - 1e-4).abs() < 1e-5, "{r:?}");

    let mut doc = load(UPDATES[0]);
    let ret = &mut doc["updates"][1]["rollout"]["returns"]["values"][5];
    *ret = Value::from(ret.as_f64().unwrap() + 0.01);
    let r = &replay_updates(&doc, BackendKind::Native).unwrap()[1];
    assert!(!r.ok() && r.max_dreturns > 1e-3, "{r:?}");

    let mut doc = load(UPDATES[0]);
    doc["updates"][0]["perms"][2][0] = Value::from(3);
    let e = replay_updates(&doc, BackendKind::Native).unwrap_err();
    assert_eq!(e.field, "updates[0].perms[2]", "{e}");

    let mut doc = load(UPDATES[1]);
    doc["updates"][1]["rollout"]["auxiliary_truths"][0]["values"][7] = Value::from(4.0);
    let e = replay_updates(&doc, BackendKind::Native).unwrap_err();
    assert!(
        e.to_string()
            .contains("label 4 is not a class index below 4"),
        "{e}"
    );
}

#[test]
fn the_numeric_heads_replay_the_old_auxiliary_path_of_training_rl_algo() {
    for name in NUMERIC {
        let doc = load(name);
        assert_eq!(
            doc["source"]["repository"], "liuandrew/training-rl-algo",
            "{name}"
        );
        let argv = doc["argv"].as_array().unwrap();
        assert!(!argv.iter().any(|w| w == "--use-new-aux"), "{name}");
    }
    // AD (N/E): the heads' targets are the env's [AD (E), AD (N)] columns in head order, and the
    // loss averages the two heads: swapped columns, or the per-head path that sums them, fail.
    let doc = load(NUMERIC[1]);
    let mut swapped = doc.clone();
    for u in swapped["updates"].as_array_mut().unwrap() {
        let v = u["rollout"]["auxiliary_truths"]["values"]
            .as_array_mut()
            .unwrap();
        v.chunks_mut(2).for_each(|pair| pair.swap(0, 1));
    }
    let r = &replay_updates(&swapped, BackendKind::Native).unwrap()[0];
    assert!(!r.ok() && r.worst_loss == "aux_sum", "{r:?}");
    let mut per_head = doc.clone();
    per_head["argv"]
        .as_array_mut()
        .unwrap()
        .push(Value::from("--use-new-aux"));
    let e = replay_updates(&per_head, BackendKind::Native).unwrap_err();
    assert!(e.to_string().contains("PPOAux sums"), "{e}");
    // With one numeric head both paths compute the same loss.
    let mut gd = load(NUMERIC[0]);
    gd["argv"]
        .as_array_mut()
        .unwrap()
        .push(Value::from("--use-new-aux"));
    assert!(replay_updates(&gd, BackendKind::Native)
        .unwrap()
        .iter()
        .all(|r| r.ok()));
    // A categorical head on the old path is no condition of the study.
    let mut fw = load(UPDATES[1]);
    fw["source"] = serde_json::json!({"repository": "liuandrew/training-rl-algo"});
    let e = replay_updates(&fw, BackendKind::Native).unwrap_err();
    assert!(e.to_string().contains("old auxiliary path"), "{e}");
}

#[test]
fn terminal_prediction_targets_are_those_the_wrapper_appended() {
    let mut doc = load(NUMERIC[2]);
    // Update 12 holds steps 192–207: most episodes time out at step 202, and the wrapper reads the
    // step count after the reset, so the target of a terminal step is 0.
    let roll = &doc["updates"][0]["rollout"];
    let masks = roll["masks"]["values"].as_array().unwrap();
    let targets = roll["auxiliary_truths"]["values"].as_array().unwrap();
    let terminal: Vec<usize> = (0..16 * 100).filter(|&s| masks[s + 100] == 0).collect();
    assert!(terminal.len() > 50, "{}", terminal.len());
    assert!(terminal.iter().all(|&s| targets[s] == 0), "{terminal:?}");
    // Read before the reset instead, those targets would be ≈ 202 / 200.
    let values = doc["updates"][0]["rollout"]["auxiliary_truths"]["values"]
        .as_array_mut()
        .unwrap();
    for &s in &terminal {
        values[s] = Value::from(1.01);
    }
    let r = &replay_updates(&doc, BackendKind::Native).unwrap()[0];
    assert!(!r.ok() && r.worst_loss == "aux_sum", "{r:?}");
}

#[test]
fn malformed_recordings_are_errors_naming_the_field_not_panics() {
    let mut doc = load(UPDATES[0]);
    doc["updates"][0]["rollout"]["obs"] = serde_json::json!({"shape": [1u64 << 40, 1u64 << 40, 24], "dtype": "float32", "values": []});
    let e = replay_updates(&doc, BackendKind::Native).unwrap_err();
    assert_eq!(e.field, "updates[0].rollout.obs.shape", "{e}");

    let mut doc = load(UPDATES[0]);
    doc["updates"][0]["params_before"]["base.gru.weight_hh_l0"] =
        serde_json::json!({"shape": [0, 0], "dtype": "float32", "values": []});
    let e = replay_updates(&doc, BackendKind::Native).unwrap_err();
    assert!(e.to_string().contains("is not [3H, H]"), "{e}");

    let mut doc = load(UPDATES[1]);
    doc["updates"][0]["adam_before"]["base.gru.bias_ih_l0"]["step"] = serde_json::json!("480");
    let e = replay_updates(&doc, BackendKind::Native).unwrap_err();
    assert_eq!(
        e.field, "updates[0].adam_before.base.gru.bias_ih_l0.step",
        "{e}"
    );

    // A rollout whose argv claims more envs than it recorded fails before any env is built; one
    // beyond the bound of a run's envs fails at the argv itself.
    let envs = |n: &str| {
        let mut doc = load(ROLLOUT);
        let argv = doc["argv"].as_array_mut().unwrap();
        let k = argv.iter().position(|w| w == "--num-processes").unwrap();
        argv[k + 1] = Value::from(n);
        replay_rollouts(&doc, Revision::PpoAux, BackendKind::Native).unwrap_err()
    };
    let e = envs("40");
    assert_eq!(e.field, "updates[0].rollout.actions", "{e}");
    let e = envs("100000000");
    assert_eq!(e.field, "argv (envs)", "{e}");
    assert!(e.to_string().contains("more than 10000"), "{e}");

    // `--flag=value` is read like `--flag value`: a wrong γ shows in the returns.
    let mut doc = load(UPDATES[0]);
    doc["argv"]
        .as_array_mut()
        .unwrap()
        .push(Value::from("--gamma=0.95"));
    let r = &replay_updates(&doc, BackendKind::Native).unwrap()[0];
    assert!(r.max_dreturns > 1e-3, "{r:?}");
}

#[test]
fn the_recorded_rollout_replays_within_tolerance() {
    let doc = load(ROLLOUT);
    let replays = replay_rollouts(&doc, Revision::PpoAux, BackendKind::Native).unwrap();
    assert_eq!(replays.len(), 14);
    for r in &replays {
        assert!(r.ok(), "{r:?}");
    }
    // Every env passes the 202-step limit inside the recording: the resets were replayed too.
    let masks = doc["updates"][13]["rollout"]["masks"]["values"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(masks, 17 * 20);
}

#[test]
fn the_terminal_prediction_rollout_replays_the_running_mean_of_lengths() {
    let doc = load(ROLLOUT_TP);
    // Recorded with training-rl-algo's environment (the paper's), replayed with it.
    assert_eq!(recorded_revision(&doc).unwrap(), Revision::Training);
    let replays = replay_rollouts(&doc, Revision::Training, BackendKind::Native).unwrap();
    assert_eq!(replays.len(), 30);
    let mut ends = 0;
    for (k, r) in replays.iter().enumerate() {
        assert!(r.ok(), "{r:?}");
        assert!(
            r.max_daux.is_some() && r.mask_mismatches == Some(0),
            "{r:?}"
        );
        let masks = doc["updates"][k]["rollout"]["masks"]["values"]
            .as_array()
            .unwrap();
        ends += masks[100..].iter().filter(|m| **m == 0).count();
        // The deque starts as [200] and holds at most 200 lengths: the 200th episode end (update 25,
        // step 404) drops the initial 200.
        if k == 24 {
            assert!(ends < 200, "{ends}");
        }
    }
    assert!(ends > 200, "{ends}");
    // Observations, values, log-probs and hidden states are kept for updates 0, 12 and 25.
    let full: Vec<u64> = replays
        .iter()
        .filter(|r| r.max_dobs.is_some() && r.max_dh.is_some())
        .map(|r| r.update_index)
        .collect();
    assert_eq!(full, [0, 12, 25]);

    // Training's ray caster gives the recorded observations exactly; ppo_aux's does not (≈1e-9).
    assert!(replays.iter().all(|r| r.max_dobs.unwrap_or(0.0) == 0.0));
    let later = replay_rollouts(&doc, Revision::PpoAux, BackendKind::Native).unwrap();
    assert!(
        later.iter().any(|r| r.max_dobs.is_some_and(|d| d > 0.0)),
        "{later:?}"
    );
}

#[test]
fn a_changed_terminal_target_shows_in_the_rollout_replay() {
    let mut doc = load(ROLLOUT_TP);
    // Update 27: after the initial 200 left the deque.
    let v = &mut doc["updates"][27]["rollout"]["auxiliary_truths"]["values"][321];
    *v = Value::from(v.as_f64().unwrap() + 1e-4);
    let replays = replay_rollouts(&doc, Revision::Training, BackendKind::Native).unwrap();
    assert!(replays[..27].iter().all(|r| r.ok()));
    assert!(
        !replays[27].ok() && (replays[27].max_daux.unwrap() - 1e-4).abs() < 1e-6,
        "{:?}",
        replays[27]
    );

    // Hidden states without the weights that computed them cannot be compared.
    let mut doc = load(ROLLOUT_TP);
    doc["updates"][3]["rollout"]["recurrent_hidden_states"] =
        doc["updates"][0]["rollout"]["recurrent_hidden_states"].clone();
    let e = replay_rollouts(&doc, Revision::Training, BackendKind::Native).unwrap_err();
    assert_eq!(e.field, "updates[3].params", "{e}");
}

#[test]
fn a_changed_action_shows_in_the_rollout_replay() {
    let mut doc = load(ROLLOUT);
    let a = &mut doc["updates"][3]["rollout"]["actions"]["values"][10];
    *a = Value::from((a.as_i64().unwrap() + 1) % 4);
    let replays = replay_rollouts(&doc, Revision::PpoAux, BackendKind::Native).unwrap();
    assert!(replays[..3].iter().all(|r| r.ok()));
    assert!(!replays[3].ok(), "{:?}", replays[3]);
}

#[test]
fn the_tools_print_one_line_per_update_and_the_summary() {
    let o = bin()
        .args(["tool", "replay-update"])
        .args(UPDATES.map(fixture))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 11, "{out}");
    assert!(
        lines[10].starts_with("replayed 10 updates, max |Δw| = "),
        "{out}"
    );

    // Each file with the environment revision its `source` names (none: ppo_aux).
    let o = bin()
        .args(["tool", "replay-rollout"])
        .arg(fixture(ROLLOUT))
        .arg(fixture(ROLLOUT_TP))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(
        out.lines()
            .last()
            .unwrap()
            .starts_with("replayed 44 rollouts, max |Δobs| = 0.000e0, "),
        "{out}"
    );
    assert!(
        out.contains("rollout    1: |Δobs| —  |Δreward| 0.00e0"),
        "{out}"
    );

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"argv": [], "hyper": {"ppo_epoch": 4}, "updates": []}"#,
    )
    .unwrap();
    let o = bin()
        .args(["tool", "replay-update"])
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("bad.json") && err.contains("hyper.num_mini_batch"),
        "{err}"
    );
}
