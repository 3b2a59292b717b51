//! Auxiliary losses over training (§K.3, Fig. 7): each agent's logged per-update loss smoothed and
//! put on a shared grid of env steps, then mean and population SD over the agents of a task.

use super::curves::{ewm_mean, interpolate};

/// EWM factor over updates (≈100 updates = 160,000 env steps at batch 1600).
pub const LOSS_ALPHA: f64 = 0.01;
/// Env steps not drawn at the start (as the learning curves, §F.1).
pub const SKIP_STEPS: f64 = 20_000.0;

/// One agent's logged losses: env steps and aux loss of each update.
pub type AgentLosses = (Vec<f64>, Vec<f64>);

/// Whether an agent logged an auxiliary loss at all: some finite, non-zero value (the control and
/// the reward tasks log zeros).
pub fn logs_a_loss(loss: &[f64]) -> bool {
    loss.iter().any(|&l| l != 0.0 && l.is_finite())
}

/// One task's loss curve over its agents.
#[derive(Debug, Clone, PartialEq)]
pub struct LossCurve {
    pub agents: usize,
    /// Env steps: the shortest agent's updates from [`SKIP_STEPS`] on.
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    /// Population SD over agents (ddof = 0, as §F.1).
    pub sd: Vec<f64>,
}

/// Fig. 7 (§K.3): smooths each agent's per-update losses (EWM, α = [`LOSS_ALPHA`]), interpolates
/// them onto the shortest agent's env steps from [`SKIP_STEPS`] on and averages them; `None`
/// without agents or without a step past [`SKIP_STEPS`].
pub fn loss_curve(agents: &[AgentLosses]) -> Option<LossCurve> {
    let shortest = agents.iter().min_by_key(|a| a.0.len())?;
    let x: Vec<f64> = shortest
        .0
        .iter()
        .copied()
        .filter(|&s| s >= SKIP_STEPS)
        .collect();
    if x.is_empty() {
        return None;
    }
    let per: Vec<Vec<f64>> = agents
        .iter()
        .map(|(s, l)| interpolate(s, &ewm_mean(l, LOSS_ALPHA), &x))
        .collect();
    let n = per.len() as f64;
    let mean: Vec<f64> = (0..x.len())
        .map(|k| per.iter().map(|a| a[k]).sum::<f64>() / n)
        .collect();
    let sd = (0..x.len())
        .map(|k| (per.iter().map(|a| (a[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt())
        .collect();
    Some(LossCurve {
        agents: agents.len(),
        x,
        mean,
        sd,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(updates: u64, loss: f64) -> AgentLosses {
        let steps: Vec<f64> = (1..=updates).map(|u| (u * 1600) as f64).collect();
        let n = steps.len();
        (steps, vec![loss; n])
    }

    #[test]
    fn curves_start_past_the_skip_on_the_shortest_agents_steps() {
        let c = loss_curve(&[agent(200, 50.0), agent(100, 40.0)]).expect("curve");
        assert_eq!(c.agents, 2);
        // The first update at or past 20,000 steps is update 13 (20,800 steps).
        assert_eq!(c.x[0], 20_800.0);
        assert_eq!(c.x.last(), Some(&160_000.0));
        assert_eq!(c.x.len(), 88);
        // Constant losses: the EWM is the constant; mean 45, population SD 5.
        assert!(c.mean.iter().all(|m| (m - 45.0).abs() < 1e-9));
        assert!(c.sd.iter().all(|s| (s - 5.0).abs() < 1e-9));
    }

    #[test]
    fn the_mean_follows_the_smoothed_losses() {
        // One agent whose loss drops from 2 to 0 at update 20: the EWM decays as (1 − α)^k.
        let steps: Vec<f64> = (1..=40u64).map(|u| (u * 1600) as f64).collect();
        let loss: Vec<f64> = (1..=40).map(|u| if u < 20 { 2.0 } else { 0.0 }).collect();
        let c = loss_curve(&[(steps, loss.clone())]).expect("curve");
        let smoothed = ewm_mean(&loss, LOSS_ALPHA);
        assert_eq!(c.mean, smoothed[12..]);
        assert!(c.sd.iter().all(|&s| s == 0.0));
        assert!(c.mean[c.mean.len() - 1] < c.mean[0]);
    }

    #[test]
    fn no_curve_without_agents_or_steps_past_the_skip() {
        assert_eq!(loss_curve(&[]), None);
        assert_eq!(loss_curve(&[agent(12, 1.0), agent(50, 1.0)]), None);
    }

    #[test]
    fn only_finite_non_zero_losses_count_as_logged() {
        assert!(!logs_a_loss(&[0.0, 0.0]));
        assert!(!logs_a_loss(&[0.0, f64::NAN, f64::INFINITY]));
        assert!(logs_a_loss(&[0.0, 0.3]));
        assert!(!logs_a_loss(&[]));
    }
}
