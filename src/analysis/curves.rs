//! Learning curves as the paper draws them (§F.1): per agent an exponentially weighted mean of the
//! finished training episodes' lengths (α = 0.001, pandas `adjust=True`), linearly interpolated onto a
//! common grid of env steps, then mean and population standard deviation over agents; grouped by
//! condition. Also each agent's final performance (Figs. 4 and 6) and scores over checkpoints as mean ±
//! SD over agents (Fig. 15).

use super::stats::{mean, sample_sd};
use std::collections::BTreeMap;

/// The paper's smoothing factor.
pub const PAPER_ALPHA: f64 = 0.001;
/// The paper's grid spacing in env steps.
pub const PAPER_SPACING: f64 = 200.0;

/// pandas `Series.ewm(alpha).mean()` with `adjust=True`: `Σ (1−α)^(t−i) x_i / Σ (1−α)^(t−i)`.
pub fn ewm_mean(values: &[f64], alpha: f64) -> Vec<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    values
        .iter()
        .map(|&x| {
            num = num * (1.0 - alpha) + x;
            den = den * (1.0 - alpha) + 1.0;
            num / den
        })
        .collect()
}

/// NumPy `interp`: piecewise-linear through `(xs, ys)` (xs non-decreasing), clamped at both ends.
pub fn interpolate(xs: &[f64], ys: &[f64], grid: &[f64]) -> Vec<f64> {
    grid.iter()
        .map(|&g| {
            if xs.is_empty() {
                return f64::NAN;
            }
            let k = xs.partition_point(|&x| x <= g);
            if k == 0 {
                ys[0]
            } else if k == xs.len() {
                ys[xs.len() - 1]
            } else {
                let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
                if x1 == x0 {
                    y1
                } else {
                    y0 + (y1 - y0) * (g - x0) / (x1 - x0)
                }
            }
        })
        .collect()
}

/// Smoothed curves of several agents on a shared grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedCurves {
    pub grid: Vec<f64>,
    pub per_agent: Vec<Vec<f64>>,
    pub mean: Vec<f64>,
    /// Population standard deviation over agents (ddof = 0).
    pub std: Vec<f64>,
}

/// One agent's finished episodes: the env step each ended at, and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSeries {
    pub steps: Vec<f64>,
    pub lengths: Vec<f64>,
}

/// §F.1 smoothing over agents; the grid runs from the latest first episode to the earliest last one.
pub fn smooth(agents: &[EpisodeSeries], alpha: f64, spacing: f64) -> SmoothedCurves {
    let usable: Vec<&EpisodeSeries> = agents.iter().filter(|a| !a.steps.is_empty()).collect();
    let start = usable
        .iter()
        .map(|a| a.steps[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let end = usable
        .iter()
        .map(|a| a.steps[a.steps.len() - 1])
        .fold(f64::INFINITY, f64::min);
    let mut grid = Vec::new();
    if usable.is_empty() || end < start {
        return SmoothedCurves {
            grid,
            per_agent: vec![],
            mean: vec![],
            std: vec![],
        };
    }
    let mut x = start;
    while x < end {
        grid.push(x);
        x += spacing;
    }
    let per_agent: Vec<Vec<f64>> = usable
        .iter()
        .map(|a| interpolate(&a.steps, &ewm_mean(&a.lengths, alpha), &grid))
        .collect();
    let n = per_agent.len() as f64;
    let mean: Vec<f64> = (0..grid.len())
        .map(|k| per_agent.iter().map(|c| c[k]).sum::<f64>() / n)
        .collect();
    let std = (0..grid.len())
        .map(|k| {
            (per_agent
                .iter()
                .map(|c| (c[k] - mean[k]).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        })
        .collect();
    SmoothedCurves {
        grid,
        per_agent,
        mean,
        std,
    }
}

impl EpisodeSeries {
    /// An agent's `episodes` columns (the env step each episode ended at, its length) as floats.
    pub fn from_columns(steps: &[u64], lengths: &[u32]) -> Self {
        EpisodeSeries {
            steps: steps.iter().map(|&x| x as f64).collect(),
            lengths: lengths.iter().map(|&x| f64::from(x)).collect(),
        }
    }
}

/// Items grouped by their condition (any ordered key): keys in order, each key's items in the
/// order given.
pub fn by_condition<K: Ord, V>(items: impl IntoIterator<Item = (K, V)>) -> BTreeMap<K, Vec<V>> {
    let mut by: BTreeMap<K, Vec<V>> = BTreeMap::new();
    for (k, v) in items {
        by.entry(k).or_default().push(v);
    }
    by
}

/// §F.1 smoothing of each condition's agents ([`smooth`] per key of [`by_condition`], in key
/// order): the learning curves Figs. 4, 6, 8 and 15 draw.
pub fn smooth_by_condition<K: Ord>(
    agents: impl IntoIterator<Item = (K, EpisodeSeries)>,
    alpha: f64,
    spacing: f64,
) -> Vec<(K, SmoothedCurves)> {
    by_condition(agents)
        .into_iter()
        .map(|(k, series)| {
            let curves = smooth(&series, alpha, spacing);
            (k, curves)
        })
        .collect()
}

/// The env step an agent's last episode ended at (0 without episodes).
pub fn last_step(steps: &[u64]) -> u64 {
    steps.iter().copied().max().unwrap_or(0)
}

/// An agent's final performance (Figs. 4 and 6, and the fidelity measure): the mean length of the
/// episodes that ended in the last `window` env steps (NaN without episodes).
pub fn final_mean_length(steps: &[u64], lengths: &[u32], window: u64) -> f64 {
    let last = last_step(steps);
    let (sum, n) = steps
        .iter()
        .zip(lengths)
        .filter(|(s, _)| **s + window > last)
        .fold((0.0, 0usize), |(s, n), (_, l)| (s + f64::from(*l), n + 1));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// One series' final performance over its agents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalPerformance {
    pub agents: usize,
    /// Mean of the agents' [`final_mean_length`]s.
    pub mean: f64,
    /// Their sample SD (ddof = 1; NaN below two agents).
    pub sd: f64,
}

/// Figs. 4 and 6's final performance per series: for each of `series`, the agents whose series
/// (`of`, one per value of `finals`) it is.
pub fn final_performance<K: PartialEq>(
    series: &[K],
    of: &[K],
    finals: &[f64],
) -> Vec<FinalPerformance> {
    series
        .iter()
        .map(|key| {
            let v: Vec<f64> = of
                .iter()
                .zip(finals)
                .filter(|(k, _)| *k == key)
                .map(|(_, f)| *f)
                .collect();
            FinalPerformance {
                agents: v.len(),
                mean: mean(&v),
                sd: sample_sd(&v),
            }
        })
        .collect()
}

/// A score over training: per checkpoint, its mean and population SD over agents (ddof = 0, as
/// the curves').
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckpointCurve {
    pub agents: usize,
    /// The checkpoints' env steps, ascending.
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
}

/// Fig. 15 C and D: agents' scores, each as `(env steps, value)` columns of one row per checkpoint,
/// as mean ± population SD over the agents that have a value at each checkpoint.
pub fn over_checkpoints(agents: &[(&[u64], &[f64])]) -> CheckpointCurve {
    let mut cells: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for (steps, values) in agents {
        for (s, v) in steps.iter().zip(values.iter()) {
            cells.entry(*s).or_default().push(*v);
        }
    }
    let mut out = CheckpointCurve {
        agents: agents.len(),
        ..CheckpointCurve::default()
    };
    for (steps, v) in cells {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        out.x.push(steps as f64);
        out.mean.push(m);
        out.sd
            .push((v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ewm_matches_pandas_adjust_true() {
        // pandas: Series([1, 2, 3]).ewm(alpha=0.5).mean() = [1.0, 1.6666…, 2.428571…]
        let e = ewm_mean(&[1.0, 2.0, 3.0], 0.5);
        assert!((e[0] - 1.0).abs() < 1e-15);
        assert!((e[1] - 5.0 / 3.0).abs() < 1e-15);
        assert!((e[2] - 17.0 / 7.0).abs() < 1e-15);
        let constant = ewm_mean(&[4.0; 50], 0.001);
        assert!(constant.iter().all(|v| (v - 4.0).abs() < 1e-12));
    }

    #[test]
    fn interpolation_is_linear_and_clamped() {
        let y = interpolate(
            &[0.0, 10.0, 10.0, 20.0],
            &[0.0, 10.0, 30.0, 40.0],
            &[-5.0, 5.0, 15.0, 25.0],
        );
        assert_eq!(y, vec![0.0, 5.0, 35.0, 40.0]);
    }

    #[test]
    fn mean_and_population_std_over_agents() {
        let a = EpisodeSeries {
            steps: vec![0.0, 1000.0],
            lengths: vec![100.0, 100.0],
        };
        let b = EpisodeSeries {
            steps: vec![200.0, 1200.0],
            lengths: vec![50.0, 50.0],
        };
        let s = smooth(&[a, b], 0.001, 200.0);
        assert_eq!(s.grid, vec![200.0, 400.0, 600.0, 800.0]);
        assert!(s.mean.iter().all(|m| (m - 75.0).abs() < 1e-12));
        assert!(s.std.iter().all(|d| (d - 25.0).abs() < 1e-12));
    }

    #[test]
    fn smoothing_by_condition_groups_agents_in_key_order() {
        let agent = |len: u32| EpisodeSeries::from_columns(&[0, 1000], &[len, len]);
        assert_eq!(agent(7).steps, [0.0, 1000.0]);
        assert_eq!(agent(7).lengths, [7.0, 7.0]);
        let by = by_condition([("b", 1), ("a", 2), ("b", 3)]);
        assert_eq!(
            by.into_iter().collect::<Vec<_>>(),
            [("a", vec![2]), ("b", vec![1, 3])]
        );
        let s = smooth_by_condition(
            [("b", agent(10)), ("a", agent(40)), ("b", agent(20))],
            0.001,
            200.0,
        );
        let keys: Vec<&str> = s.iter().map(|(k, _)| *k).collect();
        assert_eq!(keys, ["a", "b"]);
        assert_eq!(s[1].1.per_agent.len(), 2);
        assert!(s[1].1.mean.iter().all(|m| (m - 15.0).abs() < 1e-12));
        assert!(s[0].1.std.iter().all(|d| d.abs() < 1e-12));
    }

    #[test]
    fn final_mean_length_averages_the_episodes_of_the_last_window() {
        // Last step 300: a window of 100 keeps the episodes past 200 (250 and 300).
        let (steps, lengths) = ([100, 200, 250, 300], [10, 20, 30, 60]);
        assert_eq!(last_step(&steps), 300);
        assert_eq!(final_mean_length(&steps, &lengths, 100), 45.0);
        assert_eq!(final_mean_length(&steps, &lengths, 101), 110.0 / 3.0);
        assert_eq!(final_mean_length(&steps, &lengths, 1000), 30.0);
        assert_eq!(last_step(&[]), 0);
        assert!(final_mean_length(&[], &[], 100).is_nan());
    }

    #[test]
    fn final_performance_is_mean_and_sample_sd_per_series() {
        let of = ["x", "y", "x", "x"];
        let p = final_performance(&["x", "y", "z"], &of, &[10.0, 5.0, 20.0, 30.0]);
        assert_eq!((p[0].agents, p[0].mean, p[0].sd), (3, 20.0, 10.0));
        assert_eq!((p[1].agents, p[1].mean), (1, 5.0));
        assert!(p[1].sd.is_nan(), "one agent has no sample SD");
        assert_eq!(p[2].agents, 0);
        assert!(p[2].mean.is_nan());
    }

    #[test]
    fn scores_over_checkpoints_are_mean_and_population_sd_per_checkpoint() {
        let a: (&[u64], &[f64]) = (&[1_000_000, 100_000], &[0.5, 0.2]);
        let b: (&[u64], &[f64]) = (&[100_000, 1_000_000], &[0.4, 0.7]);
        // An agent scored at one more checkpoint only.
        let c: (&[u64], &[f64]) = (&[2_000_000], &[0.9]);
        let s = over_checkpoints(&[a, b, c]);
        assert_eq!(s.agents, 3);
        assert_eq!(s.x, [100_000.0, 1_000_000.0, 2_000_000.0]);
        assert!((s.mean[0] - 0.3).abs() < 1e-12 && (s.sd[0] - 0.1).abs() < 1e-12);
        assert!((s.mean[1] - 0.6).abs() < 1e-12 && (s.sd[1] - 0.1).abs() < 1e-12);
        assert_eq!((s.mean[2], s.sd[2]), (0.9, 0.0));
        assert_eq!(over_checkpoints(&[]), CheckpointCurve::default());
    }
}
