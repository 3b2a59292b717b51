//! Training runs as tables: determinism, checkpoint schedule, checkpoints loading in both backends
//! (tch with the `tch` feature), and parameter errors before any work.

mod common;
use common::bin;
use mwm_pipe::agent::params::{PpoConfig, TrainParams};
use mwm_pipe::agent::run::train;
use mwm_pipe::agent::{BackendKind, NativeNet};
use mwm_pipe::aux_tasks::{AuxTask, AuxTasks};
use mwm_pipe::maze::rng::FastRng;
use mwm_pipe::progress::Silent;
use mwm_pipe::table::{Column, Table};

fn small_params(seed: u32) -> TrainParams {
    TrainParams {
        aux: AuxTasks(vec![AuxTask::FacedWall, AuxTask::TerminalPrediction]),
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16 * 23,
        seed,
        ..TrainParams::default()
    }
}

fn small(seed: u32) -> PpoConfig {
    small_params(seed).to_config().unwrap()
}

#[test]
fn same_seed_same_tables_and_different_seed_different_tables() {
    let a = train(&small(1), &mut Silent).unwrap();
    let b = train(&small(1), &mut Silent).unwrap();
    let c = train(&small(2), &mut Silent).unwrap();
    assert!(a.curve == b.curve, "curve differs between identical runs");
    assert!(
        a.episodes == b.episodes,
        "episodes differ between identical runs"
    );
    assert!(
        a.checkpoints == b.checkpoints,
        "checkpoints differ between identical runs"
    );
    assert!(
        a.obs_rms == b.obs_rms,
        "obs_rms differs between identical runs"
    );
    assert!(
        a.checkpoints != c.checkpoints,
        "another seed gives other weights"
    );
    assert_eq!(a.curve.meta("seed"), Some("1"));
    assert_eq!(
        a.curve.meta("param.aux"),
        Some("faced_wall+terminal_prediction")
    );
}

#[test]
fn agents_in_lockstep_give_exactly_the_tables_of_training_them_alone() {
    let configs = [
        small(6),
        TrainParams {
            aux: AuxTasks(vec![]),
            ..small_params(7)
        }
        .to_config()
        .unwrap(),
    ];
    let together = mwm_pipe::agent::run::train_lockstep(&configs, &mut Silent).unwrap();
    for (c, t) in configs.iter().zip(&together) {
        let alone = train(c, &mut Silent).unwrap();
        assert!(
            t.curve == alone.curve && t.episodes == alone.episodes,
            "seed {}",
            c.params().seed
        );
        assert!(
            t.checkpoints == alone.checkpoints && t.obs_rms == alone.obs_rms,
            "seed {}",
            c.params().seed
        );
    }
}

#[test]
fn checkpoints_every_ten_updates_and_at_the_end() {
    let run = train(&small(3), &mut Silent).unwrap();
    let mut updates = run.obs_rms.u64s("update").unwrap().clone();
    updates.dedup();
    assert_eq!(updates, vec![0, 10, 20, 22]);
    let steps = run.obs_rms.u64s("env_steps").unwrap();
    assert_eq!(
        steps,
        &vec![320, 11 * 320, 21 * 320, 23 * 320],
        "checkpoint j holds (j+1)·batch steps"
    );
    let curve_steps = run.curve.u64s("env_steps").unwrap();
    assert_eq!(curve_steps.len(), 23);
    assert_eq!(curve_steps[22], 23 * 320);
    // Aux loss is logged as the sum over 4 epochs × 4 minibatches; FW at chance ≈ 1.386 each.
    let aux = run.curve.f64s("aux_loss").unwrap();
    assert!(aux[0] > 16.0 * 1.2 && aux[0] < 16.0 * 2.0, "{}", aux[0]);
}

#[test]
fn a_checkpoint_read_back_from_parquet_drives_both_backends_identically() {
    use mwm_pipe::agent::policy::{Acted, ActionMode, Policy, PolicyError};
    let config = TrainParams {
        aux: AuxTasks(vec![AuxTask::FacedWall, AuxTask::GoalDistance]),
        ..small_params(4)
    }
    .to_config()
    .unwrap();
    let run = train(&config, &mut Silent).unwrap();
    let dir = tempfile::tempdir().unwrap();
    run.write(dir.path()).unwrap();
    let ck = Table::read_parquet(&dir.path().join("checkpoints.parquet")).unwrap();
    let rms = Table::read_parquet(&dir.path().join("obs_rms.parquet")).unwrap();
    assert!(ck == run.checkpoints, "checkpoints change through Parquet");
    let last = *ck.u64s("update").unwrap().iter().max().unwrap();
    let mut native = Policy::load(&ck, &rms, last, BackendKind::Native).unwrap();
    assert_eq!(
        native.spec,
        config.model_spec(),
        "the network's shape is read from the tensors"
    );
    assert_eq!(native.env_steps, (last + 1) * config.batch() as u64);
    // Raw observations in the env's range: colours /6 and distances /MAX_LEN in [0, 1].
    let obs: Vec<f64> = (0..5 * 24).map(|k| ((k * 7) % 11) as f64 / 11.0).collect();
    let mut h1 = vec![0.1f32; 5 * 16];
    let mut o1 = Acted::default();
    let mut rng = FastRng::new(1);
    native.act(&obs, &mut h1, ActionMode::Deterministic, &mut rng, &mut o1);
    assert!(o1.actions.iter().all(|&a| a < 4));
    #[cfg(feature = "tch")]
    {
        let mut tch = Policy::load(&ck, &rms, last, BackendKind::Tch).unwrap();
        let mut h2 = vec![0.1f32; 5 * 16];
        let mut o2 = Acted::default();
        tch.act(&obs, &mut h2, ActionMode::Deterministic, &mut rng, &mut o2);
        assert_eq!(o1.actions, o2.actions);
        for (a, b) in h1
            .iter()
            .chain(&o1.values)
            .chain(&o1.actor0)
            .zip(h2.iter().chain(&o2.values).chain(&o2.actor0))
        {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
    // The first actor layer is tanh(W·h' + b) of the new hidden state, computed here in f64.
    let layout = native.spec.layout();
    let (w0, b0) = (
        layout.get("actor0.weight").unwrap(),
        layout.get("actor0.bias").unwrap(),
    );
    for env in 0..5 {
        for j in 0..16 {
            let z: f64 = (0..16)
                .map(|k| {
                    f64::from(native.params[w0.offset + j * 16 + k]) * f64::from(h1[env * 16 + k])
                })
                .sum::<f64>()
                + f64::from(native.params[b0.offset + j]);
            let got = f64::from(o1.actor0[env * 16 + j]);
            assert!(
                (got - z.tanh()).abs() < 1e-5,
                "env {env} unit {j}: {got} vs {}",
                z.tanh()
            );
        }
    }
    // The deterministic action is the arg-max of the policy's logits on normalised observations.
    let mut norm = vec![0.0f32; 5 * 24];
    mwm_pipe::agent::normalize::normalize_obs(&native.obs_rms, &obs, &mut norm);
    let (mut h, mut logits, mut v) = (vec![0.1f32; 5 * 16], vec![0.0f32; 20], vec![0.0f32; 5]);
    NativeNet::new(native.spec.clone()).act(
        &native.params,
        &norm,
        &mut h,
        &mut logits,
        &mut v,
        None,
    );
    for (b, &a) in o1.actions.iter().enumerate() {
        let lg = &logits[b * 4..b * 4 + 4];
        assert!(lg.iter().all(|&l| l <= lg[a]), "{lg:?} → {a}");
    }
    let mut hs = vec![0.0f32; 5 * 16];
    let mut sampled = Acted::default();
    native.act(&obs, &mut hs, ActionMode::Sample, &mut rng, &mut sampled);
    assert!(sampled.actions.len() == 5 && sampled.actions.iter().all(|&a| a < 4));
    assert!(matches!(
        Policy::load(&ck, &rms, last + 1, BackendKind::Native),
        Err(PolicyError::NoSuchUpdate { .. })
    ));
    // A checkpoint stage repeats an update's rows when two requested steps select it.
    let mut doubled = ck.clone();
    for (_, c) in &mut doubled.columns {
        match c {
            Column::U64(v) => v.extend(v.clone()),
            Column::Str(v) => v.extend(v.clone()),
            Column::ListU64(v) => v.extend(v.clone()),
            Column::ListF32(v) => v.extend(v.clone()),
            other => panic!("unexpected column {other:?}"),
        }
    }
    let again = Policy::load(&doubled, &rms, last, BackendKind::Native).unwrap();
    assert_eq!((again.spec, again.params), (native.spec, native.params));
}

/// Stops a run (by unwinding) after a number of updates, as a kill would.
struct StopAfter(usize);

impl mwm_pipe::progress::Progress for StopAfter {
    fn advance(&mut self, _done: u64, _total: u64, _note: &str) {
        self.0 -= 1;
        if self.0 == 0 {
            panic!("simulated kill");
        }
    }
}

#[test]
fn a_run_stopped_midway_resumes_from_its_snapshot_to_identical_tables() {
    let config = small(5);
    let whole = train(&config, &mut Silent).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let zero = std::time::Duration::ZERO;
    let stopped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        mwm_pipe::agent::run::train_resumable(&config, Some(dir.path()), zero, &mut StopAfter(15))
    }));
    assert!(stopped.is_err(), "the first attempt was interrupted");
    assert!(
        dir.path().join("snapshot.bin").is_file(),
        "a snapshot was left at update 10"
    );
    let mut count = Counting::default();
    let resumed =
        mwm_pipe::agent::run::train_resumable(&config, Some(dir.path()), zero, &mut count).unwrap();
    assert_eq!(
        count.0,
        23 - 11,
        "resumed after the update-10 checkpoint, not from scratch"
    );
    assert!(resumed.curve == whole.curve, "curve differs after resuming");
    assert!(
        resumed.episodes == whole.episodes,
        "episodes differ after resuming"
    );
    assert!(
        resumed.checkpoints == whole.checkpoints,
        "checkpoints differ after resuming"
    );
    assert!(
        resumed.obs_rms == whole.obs_rms,
        "obs_rms differs after resuming"
    );

    // A snapshot of another config, or a damaged one, is ignored: the run starts over.
    let other = TrainParams {
        lr: 3e-4,
        ..config.params().clone()
    }
    .to_config()
    .unwrap();
    let mut count = Counting::default();
    mwm_pipe::agent::run::train_resumable(&other, Some(dir.path()), zero, &mut count).unwrap();
    assert_eq!(count.0, 23);
    let snap = dir.path().join("snapshot.bin");
    let bytes = std::fs::read(&snap).unwrap();
    std::fs::write(&snap, &bytes[..bytes.len() - 10]).unwrap();
    let mut count = Counting::default();
    let again =
        mwm_pipe::agent::run::train_resumable(&other, Some(dir.path()), zero, &mut count).unwrap();
    assert_eq!(count.0, 23);
    assert!(again.curve.num_rows() == 23);
    assert_eq!(
        count.1.len(),
        1,
        "the unusable snapshot is reported: {:?}",
        count.1
    );
    assert!(
        count.1[0].contains("snapshot.bin: unreadable (damaged")
            && count.1[0].ends_with("training starts over"),
        "{:?}",
        count.1
    );
}

/// Counts updates and keeps warnings.
#[derive(Default)]
struct Counting(usize, Vec<String>);

impl mwm_pipe::progress::Progress for Counting {
    fn advance(&mut self, _done: u64, _total: u64, _note: &str) {
        self.0 += 1;
    }

    fn warn(&mut self, message: &str) {
        self.1.push(message.to_string());
    }
}

fn cli(args: &[&str]) -> std::process::Output {
    bin().args(args).output().unwrap()
}

#[test]
fn bad_training_parameters_fail_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let out = out.to_str().unwrap();
    for (set, want) in [
        (
            "total_steps=-5",
            "--set total_steps: -5 is not a whole number ≥ 0",
        ),
        ("aux=faced_wal", "unknown auxiliary task `faced_wal`"),
        (
            "width=0",
            "invalid training parameter `width`: must be at least 1",
        ),
        ("envs=0", "invalid training parameter `envs`"),
        ("speed=3", "--set speed: unknown parameter"),
        ("total_steps=100", "is less than one batch"),
        ("lr", "expected KEY=VALUE"),
    ] {
        let o = cli(&["train", "--set", set, "--out", out]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(want), "{set}: {err}");
        assert!(
            !std::path::Path::new(out).exists(),
            "{set}: nothing was written"
        );
    }
}
