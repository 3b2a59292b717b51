//! A build without the `tch` feature (the default): the name `tch` is still a valid backend, so
//! pipelines plan and keys do not depend on the build, but computing with it is an error that says
//! how to rebuild — from the library, every command that takes `--backend`, and a pipeline instance
//! (which fails alone; the rest of the pipeline runs).
#![cfg(not(feature = "tch"))]

mod common;
use common::{bin, stderr};
use mwm_pipe::agent::params::{PpoConfig, TrainParams};
use mwm_pipe::agent::policy::{Policy, PolicyError};
use mwm_pipe::agent::ppo::Trainer;
use mwm_pipe::agent::{Backend, BackendKind, TchUnavailable};
use mwm_pipe::progress::Silent;
use mwm_pipe::table::Table;
use std::path::{Path, PathBuf};
use std::process::Output;

const REBUILD: &str = "cargo build --release --features tch";

fn tiny_params() -> TrainParams {
    TrainParams {
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16 * 2,
        ..TrainParams::default()
    }
}

fn tiny() -> PpoConfig {
    tiny_params().to_config().unwrap()
}

fn mwm(args: &[&str]) -> Output {
    bin().args(args).output().expect("run mwm-pipe")
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/golden-update")
        .join(name)
}

#[test]
fn the_library_refuses_tch_and_says_how_to_rebuild() {
    assert_eq!("tch".parse::<BackendKind>(), Ok(BackendKind::Tch));
    assert_eq!(BackendKind::Native.available(), Ok(()));
    assert_eq!(BackendKind::Tch.available(), Err(TchUnavailable));
    assert!(TchUnavailable.to_string().contains(REBUILD));
    assert!(TchUnavailable.to_string().contains("bash scripts/setup.sh"));
    assert!(matches!(
        Backend::new(BackendKind::Tch, tiny().model_spec()),
        Err(TchUnavailable)
    ));

    let config = TrainParams {
        backend: BackendKind::Tch,
        ..tiny_params()
    }
    .to_config();
    assert!(config.is_ok(), "tch is a valid parameter value");
    let config = config.unwrap();
    let e = Trainer::new(config).err().map(|e| (e.field, e.message));
    assert_eq!(e, Some(("backend", TchUnavailable.to_string())));

    let run = mwm_pipe::agent::run::train(&tiny(), &mut Silent).unwrap();
    let dir = tempfile::tempdir().unwrap();
    run.write(dir.path()).unwrap();
    let read = |name: &str| Table::read_parquet(&dir.path().join(name)).unwrap();
    let (ck, rms) = (read("checkpoints.parquet"), read("obs_rms.parquet"));
    assert!(Policy::load(&ck, &rms, 1, BackendKind::Native).is_ok());
    let e = Policy::load(&ck, &rms, 1, BackendKind::Tch).err();
    assert!(
        matches!(e, Some(PolicyError::Backend(TchUnavailable))),
        "{e:?}"
    );
}

#[test]
fn replays_with_tch_name_the_backend() {
    use mwm_pipe::agent::replay::{replay_rollouts, replay_updates};
    let doc = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(fixture(name)).unwrap()).unwrap()
    };
    let e = replay_updates(&doc("north_poster_control.json"), BackendKind::Tch).unwrap_err();
    assert_eq!(e.field, "backend");
    assert!(e.message.contains(REBUILD), "{e}");
    let e = replay_rollouts(
        &doc("rollout_north_poster_control_20envs.json"),
        mwm_pipe::maze::Revision::PpoAux,
        BackendKind::Tch,
    )
    .unwrap_err();
    assert_eq!(e.field, "backend");
}

#[test]
fn every_command_taking_a_backend_fails_cleanly_for_tch() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run").display().to_string();
    let update = fixture("north_poster_control.json").display().to_string();
    let rollout = fixture("rollout_north_poster_control_20envs.json")
        .display()
        .to_string();
    let commands: [&[&str]; 4] = [
        &[
            "train",
            "--quiet",
            "--set",
            "backend=tch",
            "--set",
            "total_steps=3200",
            "--out",
            &out,
        ],
        &["bench", "train", "--backend", "tch", "--updates", "1"],
        &["tool", "replay-update", "--backend", "tch", &update],
        &["tool", "replay-rollout", "--backend", "tch", &rollout],
    ];
    for args in commands {
        let o = mwm(args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(REBUILD), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(
        !Path::new(&out).exists(),
        "nothing written for a refused run"
    );
}

#[test]
fn a_tch_instance_plans_and_fails_alone_when_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tch.yaml");
    std::fs::write(
        &file,
        "name: tch
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 1280, variant: 4_wall_colors}
stages:
  train: {kind: train}
  checkpoints: {kind: checkpoint, inputs: [train], params: {updates: [0, 3]}}
  native: {kind: rollout-collect, inputs: [checkpoints], params: {starts: representation_rim}}
  tch: {kind: rollout-collect, inputs: [checkpoints], params: {starts: representation_rim, backend: tch}}
",
    )
    .unwrap();
    let file = file.display().to_string();
    let data = dir.path().join("data").display().to_string();
    let reports = dir.path().join("reports").display().to_string();
    let with = |cmd: &[&str]| {
        let mut args = vec!["--data", &data, "--reports", &reports];
        args.extend(cmd);
        args.push(&file);
        mwm(&args)
    };

    let o = with(&["plan"]);
    assert!(o.status.success(), "{}", stderr(&o));

    let o = with(&["run", "--quiet"]);
    let (out, err) = (String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert_eq!(o.status.code(), Some(1), "{out}{err}");
    assert!(
        out.lines()
            .last()
            .is_some_and(|l| l.starts_with("3 ran, 0 cached, 1 failed in ")),
        "{out}"
    );
    assert!(
        err.contains("failed: tch: ") && err.contains(REBUILD),
        "{err}"
    );
}
