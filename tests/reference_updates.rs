//! The PPO update and the rollout collection against the reference training code itself: updates and
//! a rollout recorded from it (tests/fixtures/golden-update) replay within 1e-5, and a changed
//! recording is reported.

use mwm_pipe::agent::replay::{replay_rollouts, replay_updates, TOLERANCE};
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::Revision;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/golden-update")
        .join(name)
}

fn load(name: &str) -> Value {
    let text = std::fs::read_to_string(fixture(name)).expect("fixture is part of the repository");
    serde_json::from_str(&text).expect("valid JSON")
}

const UPDATES: [&str; 2] = ["north_poster_control.json", "north_poster_faced_wall.json"];
const ROLLOUT: &str = "rollout_north_poster_control_20envs.json";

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
    let bin = env!("CARGO_BIN_EXE_mwm-pipe");
    let o = Command::new(bin)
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
    assert_eq!(lines.len(), 5, "{out}");
    assert!(
        lines[4].starts_with("replayed 4 updates, max |Δw| = "),
        "{out}"
    );

    let o = Command::new(bin)
        .args(["tool", "replay-rollout"])
        .arg(fixture(ROLLOUT))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(
        out.lines()
            .last()
            .unwrap()
            .starts_with("replayed 14 rollouts, max |Δobs| = "),
        "{out}"
    );

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"argv": [], "hyper": {"ppo_epoch": 4}, "updates": []}"#,
    )
    .unwrap();
    let o = Command::new(bin)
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
