//! The gradient probe of §H.2 (Figs. 11–12) on a [`Trainer`]'s envs: a warm-up that re-estimates
//! the reward normaliser, then per checkpoint small batches (and, for supervised tasks, large
//! reference batches), each giving loss-specific gradients flattened over all parameters. No
//! optimiser step is taken. It runs the agent, so it lives here; the statistics over its cosines
//! ([`cosine`], [`crate::analysis::gradients::running_mean`]) are in analysis.

use crate::agent::loss::LossWeights;
use crate::agent::normalize::RunningMeanStd;
use crate::agent::ppo::{GradientRequest, Trainer};
use crate::analysis::gradients::cosine;

/// The procedure's sizes and the original code's quirks (§H.2), defaults = what made the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeOptions {
    /// Warm-up: batches × steps per env (gradients discarded).
    pub warmup_batches: usize,
    pub warmup_steps: usize,
    /// Small batches per checkpoint, steps per env each.
    pub batches: usize,
    pub batch_steps: usize,
    /// Reference batches per checkpoint (supervised tasks), steps per env each.
    pub reference_batches: usize,
    pub reference_steps: usize,
    /// Entropy weight inside the RL gradient (1.0 for numerical tasks in the original code, 0.01
    /// otherwise).
    pub entropy_weight: f32,
    /// Aux-target columns zeroed (the original TP gradients had no targets attached).
    pub zero_targets: Vec<usize>,
    /// Reward tasks: normalised rewards at or above this are goal rewards, removed for the
    /// "pure bonus" gradient.
    pub goal_reward: f32,
    /// Reward tasks: normalised rewards at or above this are counted as goal rewards earned.
    pub count_reward: f32,
}

/// Which kind of auxiliary task the agent has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    /// Heads on the actor (numerical or categorical): aux gradient vs reference RL gradients.
    Supervised,
    /// A reward bonus: full RL gradient vs the gradient with goal rewards removed.
    Reward,
}

/// One small batch's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchCosine {
    /// Index in the checkpoint's list.
    pub checkpoint: usize,
    pub batch: usize,
    /// Reward tasks: goal rewards earned in the batch.
    pub goal_rewards: Option<u64>,
    pub cosine: f64,
}

/// A checkpoint to probe: its weights and observation statistics.
pub struct ProbeCheckpoint<'a> {
    pub params: &'a [f32],
    pub obs_rms: &'a RunningMeanStd,
}

/// Runs §H.2 on `trainer` (built from the agent's training config, its envs seeded as in
/// training). The warm-up uses the first checkpoint's weights; each checkpoint then starts a new
/// rollout storage (hidden state zero) and continues the same envs. `progress` is told each
/// finished checkpoint.
pub fn probe(
    trainer: &mut Trainer,
    checkpoints: &[ProbeCheckpoint],
    kind: TaskKind,
    o: &ProbeOptions,
    progress: &mut dyn FnMut(usize),
) -> Vec<BatchCosine> {
    let Some(first) = checkpoints.first() else {
        return Vec::new();
    };
    trainer.load_policy(first.params, first.obs_rms);
    trainer.restart_rollouts(o.warmup_steps, false);
    for _ in 0..o.warmup_batches {
        trainer.probe_rollout();
    }
    let rl = LossWeights {
        policy: 1.0,
        value: trainer.config.params.value_coef,
        entropy: o.entropy_weight,
        aux: 0.0,
    };
    let aux = LossWeights {
        policy: 0.0,
        value: 0.0,
        entropy: 0.0,
        aux: trainer.config.params.aux_coef,
    };
    let request = |weights: LossWeights, drop: Option<f32>| GradientRequest {
        weights,
        drop_rewards_from: drop,
        zero_targets: o.zero_targets.clone(),
    };
    let mut out = Vec::new();
    for (c, ck) in checkpoints.iter().enumerate() {
        trainer.load_policy(ck.params, ck.obs_rms);
        trainer.restart_rollouts(o.batch_steps, false);
        match kind {
            TaskKind::Supervised => {
                let small: Vec<Vec<f32>> = (0..o.batches)
                    .map(|_| trainer.probe_gradients(&[request(aux, None)]).0.remove(0))
                    .collect();
                trainer.restart_rollouts(o.reference_steps, true);
                let refs: Vec<Vec<f32>> = (0..o.reference_batches)
                    .map(|_| trainer.probe_gradients(&[request(rl, None)]).0.remove(0))
                    .collect();
                for (b, g) in small.iter().enumerate() {
                    let mean = refs.iter().map(|r| cosine(g, r)).sum::<f64>() / refs.len() as f64;
                    out.push(BatchCosine {
                        checkpoint: c,
                        batch: b,
                        goal_rewards: None,
                        cosine: mean,
                    });
                }
            }
            TaskKind::Reward => {
                let full = LossWeights {
                    entropy: 0.01,
                    ..rl
                };
                for b in 0..o.batches {
                    let (g, rewards) = trainer.probe_gradients(&[
                        request(full, None),
                        request(full, Some(o.goal_reward)),
                    ]);
                    let goals = rewards.iter().filter(|&&r| r >= o.count_reward).count();
                    out.push(BatchCosine {
                        checkpoint: c,
                        batch: b,
                        goal_rewards: Some(goals as u64),
                        cosine: cosine(&g[0], &g[1]),
                    });
                }
            }
        }
        progress(c);
    }
    out
}
