//! Gradient cosine similarity between the RL loss and an auxiliary loss (§H.2, Figs. 11–12), and
//! the statistics the paper reports on them: pure functions tested on analytic cases. The probe
//! that computes the gradients by running the trainer is [`crate::agent::probe`].

pub use super::stats::mean_ci;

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
