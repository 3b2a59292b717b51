//! Small statistics shared by the analyses and reports: Student-t confidence intervals (statrs,
//! checked against scipy), ordinary least squares with R² (scipy's `linregress`) and the
//! two-sample Student t-test (scipy's `ttest_ind`), and the percentiles and box-plot statistics
//! the figures draw (NumPy's `percentile`, matplotlib's `boxplot`).

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Arithmetic mean (NaN for no values).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (ddof = 1, as pandas' `std()`; NaN below two values).
pub fn sample_sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return f64::NAN;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Mean and two-sided confidence interval from the Student t distribution (df = n − 1, scale =
/// the standard error of the mean), as scipy's `t.interval(level, n-1, mean, sem)`. With fewer
/// than two values the interval is the mean itself.
pub fn mean_ci(values: &[f64], level: f64) -> (f64, f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, mean, mean);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let sem = (var / n).sqrt();
    let t = StudentsT::new(0.0, 1.0, n - 1.0)
        .map(|d| d.inverse_cdf(0.5 + level / 2.0))
        .unwrap_or(f64::NAN);
    (mean, mean - t * sem, mean + t * sem)
}

/// Ordinary least squares of `y` on `x` (scipy `linregress`): `(slope, intercept, r²)`. `None`
/// with fewer than two points or no spread in `x`.
pub fn linregress(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let (mx, my) = (
        x[..n].iter().sum::<f64>() / n as f64,
        y[..n].iter().sum::<f64>() / n as f64,
    );
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (a, b) in x[..n].iter().zip(&y[..n]) {
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
        sxy += (a - mx) * (b - my);
    }
    if sxx == 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let r2 = if syy == 0.0 {
        0.0
    } else {
        sxy * sxy / (sxx * syy)
    };
    Some((slope, my - slope * mx, r2))
}

/// Two-sided two-sample Student t-test with pooled (equal) variances, as scipy's
/// `ttest_ind(a, b)`: `(t, p)` with df = n_a + n_b − 2 and t > 0 when `a`'s mean is larger. `None`
/// with fewer than two values in either sample, or when both have no spread (t undefined).
pub fn ttest_ind(a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (ma, mb) = (a.iter().sum::<f64>() / na, b.iter().sum::<f64>() / nb);
    let ss = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    let df = na + nb - 2.0;
    let pooled = (ss(a, ma) + ss(b, mb)) / df;
    let se = (pooled * (1.0 / na + 1.0 / nb)).sqrt();
    if se == 0.0 || !se.is_finite() {
        return None;
    }
    let t = (ma - mb) / se;
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    // 2·sf(|t|), computed from the upper tail so small p keep their precision.
    let p = (2.0 * dist.sf(t.abs())).min(1.0);
    Some((t, p))
}

/// The same test from each sample's mean, sample SD and size (what a summary table keeps), for
/// comparisons read from tables that no longer hold the values themselves.
pub fn ttest_from_summary(a: (f64, f64, usize), b: (f64, f64, usize)) -> Option<(f64, f64)> {
    let ((ma, sa, na), (mb, sb, nb)) = (a, b);
    if na < 2 || nb < 2 {
        return None;
    }
    let (na, nb) = (na as f64, nb as f64);
    let df = na + nb - 2.0;
    let pooled = (sa * sa * (na - 1.0) + sb * sb * (nb - 1.0)) / df;
    let se = (pooled * (1.0 / na + 1.0 / nb)).sqrt();
    if se == 0.0 || !se.is_finite() {
        return None;
    }
    let t = (ma - mb) / se;
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    Some((t, (2.0 * dist.sf(t.abs())).min(1.0)))
}

/// NumPy's `percentile(v, q)` with the default linear method (`sorted` ascending, non-empty).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// NumPy's `median` of unsorted values (NaN for none).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    percentile(&s, 50.0)
}

/// `[whisker low, q1, median, q3, whisker high]` of the finite values, as matplotlib's `boxplot`
/// (whis = 1.5: whiskers at the furthest values within 1.5 IQR of the box); `None` without a
/// finite value.
pub fn box_stats(values: &[f64]) -> Option<[f64; 5]> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (q1, med, q3) = (
        percentile(&v, 25.0),
        percentile(&v, 50.0),
        percentile(&v, 75.0),
    );
    let iqr = q3 - q1;
    let lo = v
        .iter()
        .copied()
        .find(|x| *x >= q1 - 1.5 * iqr)
        .unwrap_or(q1);
    let hi = v
        .iter()
        .rev()
        .copied()
        .find(|x| *x <= q3 + 1.5 * iqr)
        .unwrap_or(q3);
    Some([lo, q1, med, q3, hi])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_linearly_between_ranks() {
        // Rank position q/100 · (n − 1): for [10, 20, 30, 40], 25 % sits at 0.75 → 10 + 0.75 · 10.
        let v = [10.0, 20.0, 30.0, 40.0];
        assert_eq!(percentile(&v, 25.0), 17.5);
        assert_eq!(percentile(&v, 0.0), 10.0);
        assert_eq!(percentile(&v, 100.0), 40.0);
        // 90 % at 2.7 → 30 + 0.7 · 10.
        assert!((percentile(&v, 90.0) - 37.0).abs() < 1e-12);
        assert_eq!(percentile(&[5.0], 75.0), 5.0);
        // Even count: the mean of the middle two; odd: the middle one; unsorted input is sorted.
        assert_eq!(median(&[40.0, 10.0, 30.0, 20.0]), 25.0);
        assert_eq!(median(&[3.5, -1.0, 7.0, 2.0, 2.0, 9.0, 0.25]), 2.0);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn box_stats_follow_numpy_percentiles_and_matplotlib_whiskers() {
        // Quartiles of [1, 2, 3, 4, 100] at ranks 1, 2, 3 = [2, 3, 4]; IQR 2, so the upper whisker
        // stops at 4 (the last value ≤ 4 + 3) and 100 is an outlier, not drawn.
        assert_eq!(
            box_stats(&[100.0, 3.0, 1.0, 4.0, 2.0]),
            Some([1.0, 2.0, 3.0, 4.0, 4.0])
        );
        // [-50, 0, 1, 2, 3]: q1 0, q3 2, IQR 2; -50 < 0 − 3 is an outlier, the whisker stops at 0.
        assert_eq!(
            box_stats(&[3.0, 2.0, 1.0, 0.0, -50.0]),
            Some([0.0, 0.0, 1.0, 2.0, 3.0])
        );
        // Non-finite values are dropped before the quartiles.
        assert_eq!(
            box_stats(&[f64::NAN, 4.0, f64::INFINITY, 2.0]),
            Some([2.0, 2.5, 3.0, 3.5, 4.0])
        );
        assert_eq!(box_stats(&[f64::NAN]), None);
        assert_eq!(box_stats(&[]), None);
    }

    #[test]
    fn confidence_interval_matches_scipy() {
        // scipy 1.17: st.t.interval(0.95, 4, loc=3.0, scale=st.sem([1, 2, 3, 4, 5]))
        //   = (1.0367568385224428, 4.963243161477557)
        let (m, lo, hi) = mean_ci(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95);
        assert_eq!(m, 3.0);
        assert!((lo - 1.0367568385224428).abs() < 1e-9, "{lo}");
        assert!((hi - 4.963243161477557).abs() < 1e-9, "{hi}");
        // n = 200 (10 agents × 20 batches): st.t.ppf(0.975, 199) = 1.9719565442517533.
        let v: Vec<f64> = (0..200).map(|k| (k % 7) as f64).collect();
        let (m, lo, _) = mean_ci(&v, 0.95);
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 199.0).sqrt();
        assert!(((m - lo) / (sd / 200f64.sqrt()) - 1.9719565442517533).abs() < 1e-9);
        assert_eq!(mean_ci(&[0.5], 0.95), (0.5, 0.5, 0.5));
    }

    #[test]
    fn linregress_matches_scipy() {
        // scipy 1.17: linregress([1, 2, 3, 4, 5], [2, 4, 5, 4, 5]) → slope 0.6, intercept 2.2,
        // rvalue 0.7745966692414835 (r² = 0.6).
        let (slope, intercept, r2) =
            linregress(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).unwrap();
        assert!((slope - 0.6).abs() < 1e-12 && (intercept - 2.2).abs() < 1e-12);
        assert!((r2 - 0.7745966692414835f64.powi(2)).abs() < 1e-12);
        assert_eq!(linregress(&[1.0, 1.0], &[0.0, 1.0]), None);
        assert_eq!(linregress(&[1.0], &[0.0]), None);
    }

    #[test]
    fn ttest_from_summary_equals_the_test_on_the_values() {
        let a = [103.5, 97.2, 110.8, 88.1, 101.0, 95.5];
        let b = [70.2, 64.9, 81.3, 75.0];
        let (t, p) = ttest_ind(&a, &b).unwrap();
        let s = |v: &[f64]| (mean(v), sample_sd(v), v.len());
        let (t2, p2) = ttest_from_summary(s(&a), s(&b)).unwrap();
        assert!(
            (t - t2).abs() < 1e-12 && (p - p2).abs() < 1e-12,
            "{t} {t2} {p} {p2}"
        );
        assert_eq!(ttest_from_summary((1.0, 0.5, 1), s(&b)), None);
        assert_eq!(ttest_from_summary((1.0, 0.0, 3), (1.0, 0.0, 3)), None);
    }

    #[test]
    fn ttest_ind_matches_scipy() {
        // scipy 1.17.1: r = scipy.stats.ttest_ind(a, b); (r.statistic, r.pvalue) for each (a, b).
        let cases: [(&[f64], &[f64], f64, f64); 4] = [
            (
                &[1.0, 2.0, 3.0, 4.0, 5.0],
                &[2.0, 4.0, 6.0, 8.0, 10.0],
                -1.8973665961010275,
                0.09434977284243762,
            ),
            (
                &[103.5, 97.2, 110.8, 88.1, 101.0, 95.5],
                &[70.2, 64.9, 81.3, 75.0],
                5.514995640052902,
                0.0005636930452959586,
            ),
            (
                &[44.0, 47.5, 41.2],
                &[70.1, 66.3, 72.8, 69.0, 75.4, 61.9, 68.8],
                -8.833994774759718,
                2.124492251755919e-05,
            ),
            (
                &[1.5, 1.5, 1.6],
                &[1.5, 1.6, 1.4, 1.55],
                0.3610320047396035,
                0.7328283474517816,
            ),
        ];
        for (a, b, t, p) in cases {
            let (tt, pp) = ttest_ind(a, b).unwrap();
            assert!((tt - t).abs() <= 1e-10, "{a:?} {b:?}: t {tt} vs {t}");
            assert!((pp - p).abs() <= 1e-10, "{a:?} {b:?}: p {pp} vs {p}");
        }
        assert_eq!(ttest_ind(&[1.0], &[1.0, 2.0]), None);
        assert_eq!(ttest_ind(&[3.0, 3.0], &[3.0, 3.0]), None);
    }
}
