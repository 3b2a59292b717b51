//! Evaluation rollouts of a trained checkpoint from the shipped Appendix B.1 starts: rows are poses,
//! replaying the recorded actions through a fresh env reproduces every row, and collection is
//! deterministic.

use mwm_pipe::agent::evaluate::collect;
use mwm_pipe::agent::params::TrainParams;
use mwm_pipe::agent::policy::{ActionMode, Policy};
use mwm_pipe::agent::run::train;
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::starts::read_csv;
use mwm_pipe::maze::{Action, MazeEnv, Variant};
use mwm_pipe::progress::Silent;
use std::path::PathBuf;

#[test]
fn rollouts_from_the_evaluation_starts_replay_exactly_and_are_deterministic() {
    let config = TrainParams {
        variant: Variant::FourWallColours,
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16 * 11,
        seed: 2,
        ..TrainParams::default()
    }
    .to_config()
    .unwrap();
    let run = train(&config, &mut Silent).unwrap();
    let last = *run
        .checkpoints
        .u64s("update")
        .unwrap()
        .iter()
        .max()
        .unwrap();
    let mut policy =
        Policy::load(&run.checkpoints, &run.obs_rms, last, BackendKind::Native).unwrap();
    let starts = read_csv(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/reference/starts/evaluation.csv"),
    )
    .unwrap();
    assert_eq!(starts.len(), 100);
    let env_config = config.env_config();
    let r = collect(
        &mut policy,
        env_config,
        &starts,
        ActionMode::Deterministic,
        0,
    );
    assert_eq!(
        r,
        collect(
            &mut policy,
            env_config,
            &starts,
            ActionMode::Deterministic,
            0
        )
    );
    assert_eq!(r.lengths.len(), 100);
    let total: u32 = r.lengths.iter().map(|l| l + 1).sum();
    assert_eq!(r.t.len() as u32, total, "one row per pose, start included");
    let mut row = 0;
    for (k, start) in starts.iter().enumerate() {
        let len = r.lengths[k];
        assert!(
            len >= 1 && len <= env_config.max_episode_len(),
            "episode {k}: {len}"
        );
        let mut env = MazeEnv::new(env_config, 0);
        env.start_episode(*start);
        for t in 0..=len {
            assert_eq!((r.episode[row], r.t[row]), (k as u32, t));
            assert_eq!(r.actor0[row].len(), 16);
            assert!(r.actor0[row].iter().all(|a| a.abs() < 1.0));
            if t == 0 {
                assert_eq!((r.action[row], r.reward[row]), (None, None));
            } else {
                let step = env.step(Action::ALL[usize::from(r.action[row].unwrap())]);
                assert_eq!(r.reward[row], Some(step.reward));
                assert_eq!(step.done, t == len, "episode {k} ends at its last row");
            }
            let pose = env.pose();
            assert_eq!(
                (r.x[row], r.y[row], r.heading[row]),
                (pose.x, pose.y, pose.theta)
            );
            row += 1;
        }
        let last_reward = r.reward[row - 1].unwrap();
        assert_eq!(r.success[k], last_reward == 1.0);
        if !r.success[k] {
            assert_eq!(
                len,
                env_config.max_episode_len(),
                "a failed episode runs to the time limit"
            );
        }
    }
    let sampled = collect(&mut policy, env_config, &starts, ActionMode::Sample, 7);
    assert_ne!(
        sampled.action, r.action,
        "sampling takes other actions somewhere"
    );
    assert_eq!(
        sampled,
        collect(&mut policy, env_config, &starts, ActionMode::Sample, 7)
    );
}

mod stage {
    use mwm_pipe::agent::evaluate::collect;
    use mwm_pipe::agent::policy::{ActionMode, Policy};
    use mwm_pipe::agent::BackendKind;
    use mwm_pipe::maze::starts::{read_csv, to_csv, StartSet};
    use mwm_pipe::pipeline::exec::{self, Dirs, Observer, Outcome, RunOptions};
    use mwm_pipe::pipeline::spec::{load, Pipeline};
    use mwm_pipe::pipeline::store::Store;
    use mwm_pipe::progress::{Progress, Silent};
    use mwm_pipe::stages::common::train_params_of;
    use mwm_pipe::stages::REGISTRY;
    use mwm_pipe::table::Table;
    use std::path::{Path, PathBuf};

    struct Quiet;
    impl Observer for Quiet {
        fn started(&self, _id: &str) -> Box<dyn Progress + Send> {
            Box::new(Silent)
        }
        fn finished(&self, _id: &str, _outcome: &Outcome) {}
    }

    fn text(starts_file: &Path) -> String {
        format!(
            "name: roll
defaults:
  train: {{envs: 20, minibatches: 4, total_steps: 1280, variant: north_poster, seed: 3}}
stages:
  train: {{kind: train}}
  checkpoints: {{kind: checkpoint, inputs: [train], params: {{updates: [0, 3]}}}}
  evaluation: {{kind: rollout-collect, inputs: [checkpoints]}}
  sampled: {{kind: rollout-collect, inputs: [train], params: {{updates: [3], actions: sample, seed: 5}}}}
  from_file: {{kind: rollout-collect, inputs: [train], params: {{updates: [3], starts: '{}'}}}}
",
            starts_file.display()
        )
    }

    fn table(p: &Pipeline, dirs: &Dirs, stage: &str, name: &str) -> Table {
        let inst = p
            .instances
            .iter()
            .find(|i| p.stages[i.stage].name == stage)
            .unwrap();
        let dir = Store::new(&dirs.store).entry_dir(p.stages[inst.stage].kind.kind(), &inst.key);
        Table::read_parquet(&dir.join(format!("{name}.parquet"))).unwrap()
    }

    fn key(p: &Pipeline, stage: &str) -> String {
        p.instances
            .iter()
            .find(|i| p.stages[i.stage].name == stage)
            .unwrap()
            .key
            .clone()
    }

    #[test]
    fn the_stage_records_every_pose_of_the_evaluation_episodes_of_each_checkpoint() {
        let tmp = tempfile::tempdir().unwrap();
        let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
        let starts_file = tmp.path().join("two.csv");
        let two = StartSet::RepresentationRim.generate()[..2].to_vec();
        std::fs::write(&starts_file, to_csv(&two)).unwrap();
        let p = load(&text(&starts_file), "roll.yaml", &[], &REGISTRY).unwrap();
        let s = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
        assert_eq!(
            s.count(|o| matches!(o, Outcome::Ran { .. })),
            5,
            "{:?}",
            s.outcomes
        );

        // A checkpoint input: every checkpoint it holds, the 100 evaluation starts each.
        let traj = table(&p, &dirs, "evaluation", "trajectories");
        let eps = table(&p, &dirs, "evaluation", "episodes");
        let ep_updates = eps.u64s("update").unwrap();
        assert_eq!(ep_updates.len(), 200);
        assert_eq!(ep_updates[..100], [0; 100]);
        assert_eq!(ep_updates[100..], [3; 100]);
        let starts = read_csv(
            &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/reference/starts/evaluation.csv"),
        )
        .unwrap();
        for (k, start) in starts.iter().enumerate() {
            assert_eq!(
                (
                    eps.f64s("start_x").unwrap()[100 + k],
                    eps.f64s("start_y").unwrap()[100 + k],
                    eps.f64s("start_heading").unwrap()[100 + k]
                ),
                (start.x, start.y, start.theta),
                "episode {k} starts at Appendix B.1's start {k}"
            );
        }
        // Rows: t = 0 has no action and no reward, then one per action; the last reward says success.
        let (t, action, reward) = (
            traj.i64s("t").unwrap(),
            traj.opt_i64s("action").unwrap(),
            traj.opt_f64s("reward").unwrap(),
        );
        let lengths = eps.i64s("length").unwrap();
        let success = eps.bools("success").unwrap();
        let mut row = 0;
        for (e, (&len, &ok)) in lengths.iter().zip(success).enumerate() {
            for step in 0..=len {
                assert_eq!(t[row], step, "episode {e}");
                assert_eq!(action[row].is_none(), step == 0);
                assert_eq!(reward[row].is_none(), step == 0);
                row += 1;
            }
            assert_eq!(ok, reward[row - 1] == Some(1.0), "episode {e}");
        }
        assert_eq!(row, t.len());

        // The stage's rows are the collector's, from the checkpoint the train stage saved.
        let ck = table(&p, &dirs, "train", "checkpoints");
        let rms = table(&p, &dirs, "train", "obs_rms");
        let mut policy = Policy::load(&ck, &rms, 3, BackendKind::Native).unwrap();
        let config = train_params_of(&ck.metadata).unwrap().to_config().unwrap();
        let direct = collect(
            &mut policy,
            config.env_config(),
            &starts,
            ActionMode::Deterministic,
            0,
        );
        let first3 = ep_updates.iter().position(|&u| u == 3).unwrap();
        let row3 = traj
            .u64s("update")
            .unwrap()
            .iter()
            .position(|&u| u == 3)
            .unwrap();
        assert_eq!(traj.f64s("x").unwrap()[row3..], direct.x[..]);
        assert_eq!(traj.list_f32s("actor0").unwrap()[row3..], direct.actor0[..]);
        assert_eq!(
            lengths[first3..]
                .iter()
                .map(|&l| l as u32)
                .collect::<Vec<_>>(),
            direct.lengths
        );

        // Sampled actions differ from arg-max ones; a starts file gives its own starts.
        let sampled = table(&p, &dirs, "sampled", "trajectories");
        assert_ne!(sampled.opt_i64s("action").unwrap()[..], action[row3..]);
        let from_file = table(&p, &dirs, "from_file", "episodes");
        assert_eq!(
            from_file.f64s("start_x").unwrap(),
            &vec![two[0].x, two[1].x]
        );

        // Same params, fresh store: the same tables, bit for bit.
        let again = Dirs::under(&tmp.path().join("again"), &tmp.path().join("reports2"));
        exec::run(&p, &again, &RunOptions::default(), &Quiet).unwrap();
        assert_eq!(table(&p, &again, "sampled", "trajectories"), sampled);
        assert_eq!(table(&p, &again, "evaluation", "trajectories"), traj);

        // Editing the starts file changes that stage's key, and only its key.
        std::fs::write(&starts_file, to_csv(&two[..1])).unwrap();
        let edited = load(&text(&starts_file), "roll.yaml", &[], &REGISTRY).unwrap();
        assert_ne!(key(&edited, "from_file"), key(&p, "from_file"));
        assert_eq!(key(&edited, "sampled"), key(&p, "sampled"));
    }

    #[test]
    fn bad_rollout_params_name_the_param() {
        let cases = [
            ("{starts: no_such_file.csv}", "starts"),
            ("{actions: greedy}", "actions"),
            ("{backend: cuda}", "backend"),
            ("{steps: [1e5], updates: [3]}", "updates"),
            ("{episodes: 3}", "episodes"),
        ];
        for (params, param) in cases {
            let text = format!(
                "name: bad
stages:
  train: {{kind: train}}
  r: {{kind: rollout-collect, inputs: [train], params: {params}}}
"
            );
            let e = load(&text, "bad.yaml", &[], &REGISTRY)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("bad.yaml:4") && e.contains(param),
                "{params}: {e}"
            );
        }
    }
}

mod classify_stage {
    use mwm_pipe::pipeline::exec::{self, Dirs, Observer, Outcome, RunOptions};
    use mwm_pipe::pipeline::spec::load;
    use mwm_pipe::pipeline::store::Store;
    use mwm_pipe::progress::{Progress, Silent};
    use mwm_pipe::stages::REGISTRY;
    use mwm_pipe::table::Table;

    struct Quiet;
    impl Observer for Quiet {
        fn started(&self, _id: &str) -> Box<dyn Progress + Send> {
            Box::new(Silent)
        }
        fn finished(&self, _id: &str, _outcome: &Outcome) {}
    }

    const TEXT: &str = "name: strat
matrix:
  seed: [1, 2]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 1280, variant: north_poster}
stages:
  train: {kind: train, foreach: [seed], params: {seed: '${seed}'}}
  checkpoints: {kind: checkpoint, foreach: [seed], inputs: [train], params: {updates: [0, 3]}}
  rollouts: {kind: rollout-collect, foreach: [seed], inputs: [checkpoints]}
  model: {kind: strategy-model, params: {labels: tests/fixtures/labels-small, trees: 20}}
  strategies: {kind: classify, foreach: [seed], inputs: [rollouts, model]}
  by_rules: {kind: classify, foreach: [seed], inputs: [rollouts, model], params: {method: rules}}
";

    #[test]
    fn classify_labels_every_episode_of_every_checkpoint_and_its_fractions_add_up() {
        let tmp = tempfile::tempdir().unwrap();
        let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
        let p = load(TEXT, "strat.yaml", &[], &REGISTRY).unwrap();
        let s = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
        assert_eq!(
            s.count(|o| matches!(o, Outcome::Ran { .. })),
            p.instances.len(),
            "{:?}",
            s.outcomes
        );
        let store = Store::new(&dirs.store);
        let table = |id: &str, name: &str| {
            let inst = p.instances.iter().find(|i| i.id == id).unwrap();
            let dir = store.entry_dir(p.stages[inst.stage].kind.kind(), &inst.key);
            Table::read_parquet(&dir.join(format!("{name}.parquet"))).unwrap()
        };
        let eval = table("model", "evaluation");
        assert_eq!(
            eval.strs("method").unwrap().len(),
            4,
            "two methods × held-out and training"
        );
        assert!(
            eval.u64s("episodes").unwrap().iter().sum::<u64>() == 100,
            "50 labels, each scored by both"
        );
        for method in ["strategies", "by_rules"] {
            let labels = table(&format!("{method}[seed=1]"), "labels");
            let episodes = table("rollouts[seed=1]", "episodes");
            assert_eq!(labels.num_rows(), episodes.num_rows());
            assert_eq!(
                labels.u64s("update").unwrap(),
                episodes.u64s("update").unwrap()
            );
            let ok = episodes.bools("success").unwrap();
            for (k, class) in labels.strs("class").unwrap().iter().enumerate() {
                // §G.1: spatial classes reach the platform, stuck does not.
                match class.as_str() {
                    "stuck" => assert!(!ok[k], "{method}: episode {k}"),
                    "circling" => {}
                    _ => assert!(ok[k], "{method}: episode {k} is {class}"),
                }
            }
            let scores = labels.list_f64s("scores").unwrap();
            let conf = labels.f64s("confidence").unwrap();
            for (s, c) in scores.iter().zip(conf) {
                assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-9);
                assert_eq!(s.iter().cloned().fold(f64::MIN, f64::max), *c);
            }
            let fr = table(&format!("{method}[seed=1]"), "fractions");
            assert_eq!(fr.num_rows(), 2 * 5, "two checkpoints × five classes");
            for u in [0u64, 3] {
                let total: f64 = (0..fr.num_rows())
                    .filter(|&r| fr.u64s("update").unwrap()[r] == u)
                    .map(|r| fr.f64s("fraction").unwrap()[r])
                    .sum();
                assert!((total - 1.0).abs() < 1e-12);
            }
            let ex = table(&format!("{method}[seed=1]"), "examples");
            assert!(ex.num_rows() > 0 && ex.i64s("t").unwrap()[0] == 0);
        }
    }

    #[test]
    fn classify_without_a_model_input_says_what_to_add() {
        let text = TEXT.replace(
            "inputs: [rollouts, model]}\n  by_rules",
            "inputs: [rollouts]}\n  by_rules",
        );
        let tmp = tempfile::tempdir().unwrap();
        let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
        let p = load(&text, "strat.yaml", &[], &REGISTRY).unwrap();
        let s = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
        let failed: Vec<String> = s
            .outcomes
            .iter()
            .filter_map(|(i, o)| match o {
                Outcome::Failed { message, .. } => {
                    Some(format!("{}: {message}", p.instances[*i].id))
                }
                _ => None,
            })
            .collect();
        assert_eq!(failed.len(), 2, "{failed:?}");
        assert!(
            failed[0].contains("needs exactly one strategy-model input"),
            "{failed:?}"
        );
    }
}
