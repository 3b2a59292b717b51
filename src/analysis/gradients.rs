//! Gradient cosine similarity between the RL loss and an auxiliary loss (§H.2, Figs. 11–12), and
//! the statistics the paper reports on them.
//!
//! [`probe`] runs the procedure that produced the paper's figures on a [`Trainer`]'s envs: a
//! warm-up that re-estimates the reward normaliser, then per checkpoint small batches (and, for
//! supervised tasks, large reference batches), each giving loss-specific gradients flattened over
//! all parameters. No optimiser step is taken. The statistics ([`cosine`], [`running_mean`];
//! [`mean_ci`] from [`stats`](super::stats)) are pure functions tested on analytic cases.

pub use super::stats::mean_ci;
use crate::agent::native::LossWeights;
use crate::agent::normalize::RunningMeanStd;
use crate::agent::ppo::{GradientRequest, Trainer};

/// `u·v / (‖u‖‖v‖)`, accumulated in f64; 0 if either vector is zero.
pub fn cosine(u: &[f32], v: &[f32]) -> f64 {
    let (mut dot, mut uu, mut vv) = (0.0f64, 0.0f64, 0.0f64);
    for (&a, &b) in u.iter().zip(v) {
        let (a, b) = (f64::from(a), f64::from(b));
        dot += a * b;
        uu += a * a;
        vv += b * b;
    }
    if uu == 0.0 || vv == 0.0 {
        0.0
    } else {
        dot / (uu.sqrt() * vv.sqrt())
    }
}

/// Fig. 12's running mean: for each distinct goal-reward count in ascending order the mean cosine
/// of its batches, then an exponentially weighted mean over that sequence (pandas
/// `ewm(alpha, adjust=True).mean()`). Returns `(count, batches, mean, running mean)`.
pub fn running_mean(points: &[(u64, f64)], alpha: f64) -> Vec<(u64, usize, f64, f64)> {
    let mut by: std::collections::BTreeMap<u64, (f64, usize)> = Default::default();
    for &(n, c) in points {
        let e = by.entry(n).or_insert((0.0, 0));
        e.0 += c;
        e.1 += 1;
    }
    let (mut num, mut den) = (0.0, 0.0);
    by.into_iter()
        .map(|(n, (sum, k))| {
            let mean = sum / k as f64;
            num = mean + (1.0 - alpha) * num;
            den = 1.0 + (1.0 - alpha) * den;
            (n, k, mean, num / den)
        })
        .collect()
}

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
        value: trainer.config.value_coef,
        entropy: o.entropy_weight,
        aux: 0.0,
    };
    let aux = LossWeights {
        policy: 0.0,
        value: 0.0,
        entropy: 0.0,
        aux: trainer.config.aux_coef,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_of_a_vector_with_itself_is_one_and_with_its_negation_minus_one() {
        let u: Vec<f32> = (0..3189)
            .map(|k| ((k * 37 % 101) as f32 - 50.0) / 7.0)
            .collect();
        let neg: Vec<f32> = u.iter().map(|x| -x).collect();
        assert!((cosine(&u, &u) - 1.0).abs() < 1e-12);
        assert!((cosine(&u, &neg) + 1.0).abs() < 1e-12);
        let scaled: Vec<f32> = u.iter().map(|x| 3.0 * x).collect();
        assert!((cosine(&u, &scaled) - 1.0).abs() < 1e-6);
        assert_eq!(cosine(&[1.0, 0.0], &[0.0, 2.0]), 0.0);
        assert_eq!(cosine(&[0.0, 0.0], &[0.0, 2.0]), 0.0);
    }

    #[test]
    fn running_mean_is_pandas_ewm_adjust_true_over_per_count_means() {
        // Counts 0, 0, 2, 5 → means [1.0 (two batches), 0.0, −1.0]; pandas
        // pd.Series([1.0, 0.0, -1.0]).ewm(alpha=0.3).mean() = [1.0, 0.411764…, −0.232876…].
        let r = running_mean(&[(5, -1.0), (0, 0.5), (2, 0.0), (0, 1.5)], 0.3);
        assert_eq!(
            r.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>(),
            [(0, 2), (2, 1), (5, 1)]
        );
        assert_eq!(r[0].3, 1.0);
        assert!((r[1].3 - 0.7 / 1.7).abs() < 1e-12);
        let third = (-1.0 + 0.7 * 0.0 + 0.49 * 1.0) / (1.0 + 0.7 + 0.49);
        assert!((r[2].3 - third).abs() < 1e-12);
    }
}
