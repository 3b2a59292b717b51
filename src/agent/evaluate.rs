//! Evaluation rollouts (§E.1, Appendix B.1): a checkpoint's policy from fixed starts, every episode of
//! one checkpoint stepped together as one batch, hidden state zero at each start, until the goal or the
//! time limit. Rows are poses: `t = 0` is the start, row `t` the pose after `t` actions (`action` and
//! `reward` are those of the step into it). Each row also carries the first actor layer's activations
//! on that pose's observation, so the representation analysis reuses the same collector.

use crate::agent::policy::{Acted, ActionMode, Policy};
use crate::maze::rng::FastRng;
use crate::maze::{Action, EnvConfig, MazeEnv, Pose};

/// The rollouts of one checkpoint, one row per pose, ordered by episode then `t`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rollouts {
    pub episode: Vec<u32>,
    pub t: Vec<u32>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
    /// `None` at `t = 0`.
    pub action: Vec<Option<u8>>,
    /// `None` at `t = 0`.
    pub reward: Vec<Option<f64>>,
    /// `width` activations per row.
    pub actor0: Vec<Vec<f32>>,
    /// Per episode: actions taken, and whether the goal was reached.
    pub lengths: Vec<u32>,
    pub success: Vec<bool>,
}

/// Runs one episode per start with `policy` (`mode` = deterministic for the paper's analyses; `seed`
/// drives sampling). Deterministic: same policy and starts ⇒ same rows.
pub fn collect(
    policy: &mut Policy,
    config: EnvConfig,
    starts: &[Pose],
    mode: ActionMode,
    seed: u64,
) -> Rollouts {
    let n = starts.len();
    let w = policy.spec.width;
    let mut envs: Vec<MazeEnv> = starts
        .iter()
        .map(|&p| {
            let mut e = MazeEnv::new(config, 0);
            e.start_episode(p);
            e
        })
        .collect();
    let mut rng = FastRng::new(seed);
    let d = crate::maze::geometry::OBS_DIM;
    let mut h = vec![0.0f32; n * w];
    let mut acted = Acted::default();
    let mut lengths = vec![0u32; n];
    let mut success = vec![false; n];
    // Rows per episode (the batch advances all episodes together; the table lists them in order).
    let mut rows: Vec<Vec<Row>> = vec![Vec::new(); n];
    // Per env: the row waiting for activations (the pose it is at), and whether it has ended.
    let mut pending: Vec<Option<(Option<u8>, Option<f64>)>> = vec![Some((None, None)); n];
    let mut done = vec![false; n];
    // Only envs with a pose still waiting are run through the policy: finished episodes drop out of
    // the batch, so a checkpoint costs its episodes' total length, not 100 × the longest.
    let mut active: Vec<usize> = (0..n).collect();
    let (mut obs, mut hb) = (Vec::with_capacity(n * d), Vec::with_capacity(n * w));
    while !active.is_empty() {
        obs.clear();
        hb.clear();
        for &k in &active {
            obs.extend_from_slice(envs[k].observation());
            hb.extend_from_slice(&h[k * w..(k + 1) * w]);
        }
        policy.act(&obs, &mut hb, mode, &mut rng, &mut acted);
        for (j, &k) in active.iter().enumerate() {
            h[k * w..(k + 1) * w].copy_from_slice(&hb[j * w..(j + 1) * w]);
            let Some((action, reward)) = pending[k].take() else {
                continue;
            };
            rows[k].push(Row {
                t: envs[k].steps(),
                pose: envs[k].pose(),
                action,
                reward,
                actor0: acted.actor0[j * w..(j + 1) * w].to_vec(),
            });
            if done[k] {
                continue;
            }
            let a = acted.actions[j];
            let step = envs[k].step(Action::ALL[a]);
            lengths[k] += 1;
            if step.done {
                done[k] = true;
                // The goal step's reward is exactly 1 (it replaces any bonus); nothing else reaches 1.
                success[k] = step.reward >= 1.0;
            }
            pending[k] = Some((Some(a as u8), Some(step.reward)));
        }
        active.retain(|&k| pending[k].is_some());
    }
    let mut out = Rollouts {
        lengths,
        success,
        ..Rollouts::default()
    };
    for (k, episode) in rows.into_iter().enumerate() {
        for r in episode {
            out.episode.push(k as u32);
            out.t.push(r.t);
            out.x.push(r.pose.x);
            out.y.push(r.pose.y);
            out.heading.push(r.pose.theta);
            out.action.push(r.action);
            out.reward.push(r.reward);
            out.actor0.push(r.actor0);
        }
    }
    out
}

#[derive(Debug, Clone)]
struct Row {
    t: u32,
    pose: Pose,
    action: Option<u8>,
    reward: Option<f64>,
    actor0: Vec<f32>,
}
