//! Learning curves as the paper draws them (§F.1): per agent an exponentially weighted mean of the
//! finished training episodes' lengths (α = 0.001, pandas `adjust=True`), linearly interpolated onto a
//! common grid of env steps, then mean and population standard deviation over agents.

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
}
