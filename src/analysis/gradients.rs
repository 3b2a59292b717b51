//! Gradient cosine similarity between the RL loss and an auxiliary loss (§H.2, Figs. 11–12), and
//! the statistics the paper reports on them: pure functions tested on analytic cases. The probe
//! that computes the gradients by running the trainer is [`crate::agent::probe`].

pub use super::stats::mean_ci;
use std::collections::BTreeMap;

/// §H.2: the running mean's smoothing over ascending goal-reward counts (Fig. 12).
pub const RUNNING_ALPHA: f64 = 0.3;
/// Confidence level of Fig. 11's intervals.
pub const LEVEL: f64 = 0.95;

/// One batch's cosine: `(env steps of its checkpoint, cosine, goal rewards in the batch)`.
pub type CosinePoint = (u64, f64, Option<i64>);

/// One task's batches pooled over the agents probed with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pooled {
    /// The task as the first of its rows names it.
    pub task: String,
    pub agents: usize,
    pub points: Vec<CosinePoint>,
}

/// Figs. 11, 12 (§H.2): every agent's rows `(name, task, point)` pooled by name (ascending), each
/// agent counted once per name it has rows of; points in input then row order.
pub fn pool_agents(agents: &[Vec<(String, String, CosinePoint)>]) -> BTreeMap<String, Pooled> {
    let mut by: BTreeMap<String, Pooled> = BTreeMap::new();
    for rows in agents {
        let mut seen: Vec<&str> = Vec::new();
        for (name, task, point) in rows {
            let entry = by.entry(name.clone()).or_insert_with(|| Pooled {
                task: task.clone(),
                agents: 0,
                points: Vec::new(),
            });
            if !seen.contains(&name.as_str()) {
                entry.agents += 1;
                seen.push(name);
            }
            entry.points.push(*point);
        }
    }
    by
}

/// One row of Fig. 11's summary: `(env steps or None = pooled, n, mean, lo, hi)`.
pub type CiRow = (Option<u64>, usize, f64, f64, f64);

/// Fig. 11 (§H.2, §K.6): mean and [`LEVEL`] Student-t interval of the cosines per checkpoint
/// (ascending), then pooled over all checkpoints (none without points).
pub fn checkpoint_cis(points: &[CosinePoint]) -> Vec<CiRow> {
    let mut by: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for &(s, c, _) in points {
        by.entry(s).or_default().push(c);
    }
    let mut rows: Vec<CiRow> = by
        .iter()
        .map(|(s, v)| {
            let (m, lo, hi) = mean_ci(v, LEVEL);
            (Some(*s), v.len(), m, lo, hi)
        })
        .collect();
    let all: Vec<f64> = points.iter().map(|p| p.1).collect();
    if !all.is_empty() {
        let (m, lo, hi) = mean_ci(&all, LEVEL);
        rows.push((None, all.len(), m, lo, hi));
    }
    rows
}

/// Where a running mean first falls to or below 0, interpolated linearly between the counts
/// around it (`None` if it never does; the first count itself if it starts there).
pub fn zero_crossing(rows: &[(u64, usize, f64, f64)]) -> Option<f64> {
    let k = rows.iter().position(|r| r.3 <= 0.0)?;
    if k == 0 {
        return Some(rows[0].0 as f64);
    }
    let (c0, r0) = (rows[k - 1].0 as f64, rows[k - 1].3);
    let (c1, r1) = (rows[k].0 as f64, rows[k].3);
    Some(c0 + (c1 - c0) * r0 / (r0 - r1))
}

/// Fig. 12's curve of one reward task.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardCurve {
    /// `(goal rewards, cosine)` of every batch that counts its goal rewards (negative counts as 0).
    pub points: Vec<(u64, f64)>,
    /// `(count, batches, mean cosine, running mean)`, see [`running_mean`].
    pub run: Vec<(u64, usize, f64, f64)>,
    /// Where the running mean crosses 0 (see [`zero_crossing`]).
    pub crossing: Option<f64>,
}

/// Fig. 12 (§H.2): the cosines against goal rewards with their [`RUNNING_ALPHA`] running mean and
/// its zero crossing; `None` when no batch counts goal rewards.
pub fn reward_curve(points: &[CosinePoint]) -> Option<RewardCurve> {
    let points: Vec<(u64, f64)> = points
        .iter()
        .filter_map(|&(_, c, g)| g.map(|g| (g.max(0) as u64, c)))
        .collect();
    if points.is_empty() {
        return None;
    }
    let run = running_mean(&points, RUNNING_ALPHA);
    let crossing = zero_crossing(&run);
    Some(RewardCurve {
        points,
        run,
        crossing,
    })
}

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
    running_mean_of_counts(per_count(points), alpha)
}

/// Per goal-reward count, the sum of its batches' cosines and their number: what an agent
/// contributes to [`running_mean`], so agents can be resampled without their batches.
pub fn per_count(points: &[(u64, f64)]) -> BTreeMap<u64, (f64, usize)> {
    let mut by: BTreeMap<u64, (f64, usize)> = Default::default();
    for &(n, c) in points {
        let e = by.entry(n).or_insert((0.0, 0));
        e.0 += c;
        e.1 += 1;
    }
    by
}

/// [`running_mean`] from per-count sums and batch counts (see [`per_count`]).
pub fn running_mean_of_counts(
    by: BTreeMap<u64, (f64, usize)>,
    alpha: f64,
) -> Vec<(u64, usize, f64, f64)> {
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

    #[test]
    fn agents_pool_by_name_and_count_once() {
        let row = |name: &str, s, c| (name.to_string(), "goal_distance".to_string(), (s, c, None));
        let a = vec![
            row("GD", 1600, 0.1),
            row("GD", 1600, 0.3),
            row("GD", 81600, -0.2),
        ];
        let b = vec![row("GD", 1600, 0.2), row("AD (E)", 1600, 0.5)];
        let p = pool_agents(&[a, b]);
        assert_eq!(p.keys().collect::<Vec<_>>(), ["AD (E)", "GD"]);
        assert_eq!(p["GD"].agents, 2);
        assert_eq!(p["GD"].task, "goal_distance");
        let cos: Vec<f64> = p["GD"].points.iter().map(|q| q.1).collect();
        assert_eq!(cos, [0.1, 0.3, -0.2, 0.2]);
        assert_eq!(p["AD (E)"].agents, 1);
    }

    #[test]
    fn intervals_lie_around_the_mean_per_checkpoint_then_pooled() {
        let points = [
            (1600, 0.1, None),
            (1600, 0.3, None),
            (81600, -0.2, None),
            (81600, 0.0, None),
            (1600, 0.2, None),
        ];
        let rows = checkpoint_cis(&points);
        assert_eq!(rows.len(), 3);
        let (s, n, m, lo, hi) = rows[0];
        assert_eq!((s, n), (Some(1600), 3));
        assert!((m - 0.2).abs() < 1e-12);
        assert!(lo < m && m < hi, "{lo} {m} {hi}");
        // 95 % t interval, df = 2: 0.2 ± 4.303 · 0.1/√3.
        assert!((hi - m - 4.302_653 * 0.1 / 3f64.sqrt()).abs() < 1e-4);
        assert!((m - lo - 4.302_653 * 0.1 / 3f64.sqrt()).abs() < 1e-4);
        assert_eq!((rows[1].0, rows[1].1), (Some(81600), 2));
        assert!((rows[1].2 + 0.1).abs() < 1e-12);
        let pooled = rows[2];
        assert_eq!((pooled.0, pooled.1), (None, 5));
        assert!((pooled.2 - 0.08).abs() < 1e-12);
        assert!(checkpoint_cis(&[]).is_empty());
    }

    #[test]
    fn zero_crossing_of_a_running_mean_is_interpolated() {
        let rows = [
            (0, 1, 1.0, 1.0),
            (4, 1, 0.0, 0.5),
            (8, 1, 0.0, -0.5),
            (9, 1, 0.0, 0.2),
        ];
        assert_eq!(zero_crossing(&rows), Some(6.0));
        assert_eq!(zero_crossing(&rows[..2]), None);
        assert_eq!(zero_crossing(&[(3, 1, -1.0, -1.0)]), Some(3.0));
        // Synthetic batches: +1 below 8 goal rewards, −1 from 8 on.
        let points: Vec<(u64, f64)> = (0..20)
            .map(|n| (n, if n < 8 { 1.0 } else { -1.0 }))
            .collect();
        let c = zero_crossing(&running_mean(&points, RUNNING_ALPHA)).expect("crosses");
        assert!((8.0..9.0).contains(&c), "{c}");
    }

    #[test]
    fn a_reward_curve_needs_goal_counts() {
        assert_eq!(reward_curve(&[(1600, 0.4, None)]), None);
        let points: Vec<CosinePoint> = (0..30)
            .map(|n| (1600, if n < 10 { 0.9 } else { -0.9 }, Some(n)))
            .chain([(1600, 0.5, None), (1600, 0.9, Some(-3))])
            .collect();
        let r = reward_curve(&points).expect("curve");
        // The batch without a count is left out; a negative count is 0.
        assert_eq!(r.points.len(), 31);
        assert_eq!(r.points[30], (0, 0.9));
        assert_eq!((r.run[0].0, r.run[0].1), (0, 2));
        let c = r.crossing.expect("crosses");
        assert!((10.0..11.0).contains(&c), "{c}");
    }
}
