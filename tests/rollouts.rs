//! Evaluation rollouts of a trained checkpoint from the shipped Appendix B.1 starts: rows are poses,
//! replaying the recorded actions through a fresh env reproduces every row, and collection is
//! deterministic.

use mwm_pipe::agent::policy::{ActionMode, Policy};
use mwm_pipe::agent::ppo::PpoConfig;
use mwm_pipe::agent::run::train;
use mwm_pipe::agent::BackendKind;
use mwm_pipe::analysis::rollouts::collect;
use mwm_pipe::maze::starts::read_csv;
use mwm_pipe::maze::{Action, MazeEnv, Variant};
use mwm_pipe::progress::Silent;
use std::path::PathBuf;

#[test]
fn rollouts_from_the_evaluation_starts_replay_exactly_and_are_deterministic() {
    let config = PpoConfig {
        variant: Variant::FourWallColours,
        layout: Variant::FourWallColours.layout(),
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16 * 11,
        seed: 2,
        ..PpoConfig::default()
    };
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
