//! Verdicts that can fail: the statistics behind the findings page (src/analysis/findings.rs).
//!
//! Every claim of the paper is judged by one of a few rules, each of which has a result that
//! contradicts the claim and a result that is too uncertain to say (docs/findings.md repeats them):
//!
//! - **A level** (a value read off a figure, "≈27 steps"): the paper's value ± its read-out
//!   tolerance is a band; our 95 % interval inside the band → *confirmed* (two one-sided tests at
//!   2.5 % each), disjoint from it → *contradicted*, wider than the band → *inconclusive* (it
//!   could never lie inside), otherwise *consistent*.
//! - **A difference** ("FW is better than control, **"): the effect in the paper's direction with
//!   its 95 % Student-t interval. Lower bound above 0 → *confirmed*; upper bound below the margin
//!   δ (no effect a reader of the figure could see, or the opposite one) → *contradicted*;
//!   otherwise *consistent* when our estimate points the paper's way, else *inconclusive*.
//! - **No difference** ("n.s."): equivalence (TOST) against ±δ. Interval inside ±δ →
//!   *confirmed*; interval excluding 0 (the paper's own test would call it significant) →
//!   *contradicted*; otherwise *consistent* if the test had ≥ 80 % power to find a difference of δ,
//!   else *inconclusive*. The row prints the power and the minimum detectable effect.
//! - **An order** ("categorical > numerical > control"): the share of bootstrap resamples over
//!   agents in which it holds. ≥ 95 % → *confirmed*, ≤ 5 % → *contradicted*; in between
//!   *consistent* when it holds on our means, else *inconclusive*.
//!
//! The margin δ of a difference or an equivalence is twice the read-out tolerance of the quantity
//! (10 steps, 0.04 for scores, 0.10 for strategy shares, 0.02 for cosines): the smallest effect
//! the paper's figures would show. Means use Student-t intervals over agents; shares the same
//! interval within [0, 1], at least as wide as the Wilson interval of the pooled episodes
//! (src/analysis/findings.rs).

use super::stats::{mean, sample_sd};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, Normal, StudentsT};

/// The four verdicts, and a claim whose data this pipeline does not hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Verdict {
    Confirmed,
    Consistent,
    Inconclusive,
    Contradicted,
    /// The study, condition or figure the claim reads is not in this pipeline's reports.
    NoData,
}

impl Verdict {
    pub const ALL: [Verdict; 5] = [
        Verdict::Confirmed,
        Verdict::Consistent,
        Verdict::Inconclusive,
        Verdict::Contradicted,
        Verdict::NoData,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Verdict::Confirmed => "confirmed",
            Verdict::Consistent => "consistent",
            Verdict::Inconclusive => "inconclusive",
            Verdict::Contradicted => "contradicted",
            Verdict::NoData => "no data",
        }
    }
}

/// The 95 % two-sided level of every interval.
pub const LEVEL: f64 = 0.95;
/// Bootstrap resamples per claim (seeded: the same tables give the same page).
pub const RESAMPLES: usize = 2000;
/// Power an equivalence test must have at δ for a non-equivalent "n.s." to count as consistent.
pub const POWER: f64 = 0.8;

/// Student's t quantile (`NaN` for no degrees of freedom).
pub fn t_quantile(p: f64, df: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df)
        .map(|d| d.inverse_cdf(p))
        .unwrap_or(f64::NAN)
}

fn t_cdf(x: f64, df: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df)
        .map(|d| d.cdf(x))
        .unwrap_or(f64::NAN)
}

/// An estimate with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub estimate: f64,
    pub lo: f64,
    pub hi: f64,
}

/// Mean of `values` with its Student-t interval; `None` below two values.
pub fn mean_interval(values: &[f64]) -> Option<Interval> {
    if values.len() < 2 {
        return None;
    }
    let (m, sd, n) = (mean(values), sample_sd(values), values.len() as f64);
    let half = t_quantile(0.5 + LEVEL / 2.0, n - 1.0) * sd / n.sqrt();
    Some(Interval {
        estimate: m,
        lo: m - half,
        hi: m + half,
    })
}

/// A seeded SplitMix64: bootstrap resampling that gives the same page for the same tables.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform index below `n` (n ≥ 1; the modulo bias is below 2⁻⁵⁰ for the n used here).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// `v` resampled with replacement.
    pub fn resample<T: Clone>(&mut self, v: &[T]) -> Vec<T> {
        (0..v.len())
            .map(|_| v[self.below(v.len())].clone())
            .collect()
    }
}

/// The seed of a claim's bootstrap: a hash of its text, so rows do not share resamples.
pub fn seed_of(text: &str) -> u64 {
    let h = blake3::hash(text.as_bytes());
    u64::from_le_bytes(h.as_bytes()[..8].try_into().unwrap_or([0; 8]))
}

/// The percentile interval of `stat` over [`RESAMPLES`] resamples of every group, and the
/// statistic on the data itself; `None` when a group is empty or the statistic is not finite.
pub fn bootstrap<T: Clone>(
    groups: &[Vec<T>],
    seed: u64,
    stat: impl Fn(&[Vec<T>]) -> f64,
) -> Option<Interval> {
    if groups.iter().any(|g| g.is_empty()) {
        return None;
    }
    let estimate = stat(groups);
    if !estimate.is_finite() {
        return None;
    }
    let mut rng = Rng::new(seed);
    let mut stats: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            let r: Vec<Vec<T>> = groups.iter().map(|g| rng.resample(g)).collect();
            stat(&r)
        })
        .filter(|s| s.is_finite())
        .collect();
    if stats.len() < RESAMPLES / 2 {
        return None;
    }
    stats.sort_by(f64::total_cmp);
    let q = |p: f64| super::stats::percentile(&stats, p * 100.0);
    Some(Interval {
        estimate,
        lo: q((1.0 - LEVEL) / 2.0),
        hi: q(0.5 + LEVEL / 2.0),
    })
}

/// The share of [`RESAMPLES`] bootstrap resamples (over each group's agents) in which `holds`,
/// and whether it holds on the data itself; `None` when a group is empty.
pub fn bootstrap_share<T: Clone>(
    groups: &[Vec<T>],
    seed: u64,
    holds: impl Fn(&[Vec<T>]) -> bool,
) -> Option<(f64, bool)> {
    if groups.iter().any(|g| g.is_empty()) {
        return None;
    }
    let mut rng = Rng::new(seed);
    let hits = (0..RESAMPLES)
        .filter(|_| {
            let r: Vec<Vec<T>> = groups.iter().map(|g| rng.resample(g)).collect();
            holds(&r)
        })
        .count();
    Some((hits as f64 / RESAMPLES as f64, holds(groups)))
}

/// A level claim: our interval against the band `[lo, hi]` (the paper's value ± tolerance).
pub fn level(ours: Interval, lo: f64, hi: f64) -> Verdict {
    if ours.hi < lo || ours.lo > hi {
        Verdict::Contradicted
    } else if ours.lo >= lo && ours.hi <= hi {
        Verdict::Confirmed
    } else if ours.hi - ours.lo > hi - lo {
        Verdict::Inconclusive
    } else {
        Verdict::Consistent
    }
}

/// A two-sample comparison: the effect `a − b` with its pooled-variance Student-t interval (as
/// §F.1's `ttest_ind`), two-sided p, degrees of freedom and standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effect {
    pub interval: Interval,
    pub p: f64,
    pub df: f64,
    pub se: f64,
}

/// `a − b` by Student's pooled t (or, with `b` empty, the one-sample test of `a` against 0: paired
/// differences); `None` without two values a group or without spread.
pub fn effect(a: &[f64], b: &[f64]) -> Option<Effect> {
    let (est, se, df) = if b.is_empty() {
        let n = a.len() as f64;
        if a.len() < 2 {
            return None;
        }
        (mean(a), sample_sd(a) / n.sqrt(), n - 1.0)
    } else {
        if a.len() < 2 || b.len() < 2 {
            return None;
        }
        let (na, nb) = (a.len() as f64, b.len() as f64);
        let (va, vb) = (sample_sd(a).powi(2), sample_sd(b).powi(2));
        let pooled = ((na - 1.0) * va + (nb - 1.0) * vb) / (na + nb - 2.0);
        (
            mean(a) - mean(b),
            (pooled * (1.0 / na + 1.0 / nb)).sqrt(),
            na + nb - 2.0,
        )
    };
    if se.is_nan() || se <= 0.0 || !est.is_finite() {
        return None;
    }
    let half = t_quantile(0.5 + LEVEL / 2.0, df) * se;
    let t = est / se;
    Some(Effect {
        interval: Interval {
            estimate: est,
            lo: est - half,
            hi: est + half,
        },
        p: 2.0 * (1.0 - t_cdf(t.abs(), df)),
        df,
        se,
    })
}

/// A difference claim: `d` is the effect signed so that positive is the paper's direction.
pub fn difference(d: Interval, margin: f64) -> Verdict {
    if d.lo > 0.0 {
        Verdict::Confirmed
    } else if d.hi < margin {
        Verdict::Contradicted
    } else if d.estimate > 0.0 {
        Verdict::Consistent
    } else {
        Verdict::Inconclusive
    }
}

/// The noncentral t distribution's CDF at `t` (noncentrality `nc`, `df` degrees of freedom):
/// P((Z + nc) / √(V/df) ≤ t) = ∫ Φ(t·√(v/df) − nc) f_χ²(v) dv, integrated by Simpson's rule in
/// u = √v (which removes the χ² density's singularity at 0 for df = 1).
pub fn noncentral_t_cdf(t: f64, df: f64, nc: f64) -> f64 {
    let Ok(z) = Normal::new(0.0, 1.0) else {
        return f64::NAN;
    };
    let top = (df + 12.0 * (2.0 * df).sqrt() + 40.0).sqrt();
    const STEPS: usize = 2000;
    let h = top / STEPS as f64;
    // The density of u = √v for v ~ χ²(df): 2 u^(df−1) e^(−u²/2) / (2^(df/2) Γ(df/2)).
    let log_norm = std::f64::consts::LN_2
        - df / 2.0 * std::f64::consts::LN_2
        - statrs::function::gamma::ln_gamma(df / 2.0);
    let density = |u: f64| {
        if u == 0.0 {
            if df == 1.0 {
                log_norm.exp()
            } else {
                0.0
            }
        } else {
            ((df - 1.0) * u.ln() - u * u / 2.0 + log_norm).exp()
        }
    };
    let f = |u: f64| z.cdf(t * u / df.sqrt() - nc) * density(u);
    let mut sum = f(0.0) + f(top);
    for k in 1..STEPS {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    (sum * h / 3.0).clamp(0.0, 1.0)
}

/// The power of a two-sided t test at [`LEVEL`] to detect an effect of `delta`, with standard
/// error `se` on `df` degrees of freedom (exact: the noncentral t).
pub fn power(delta: f64, se: f64, df: f64) -> f64 {
    let crit = t_quantile(0.5 + LEVEL / 2.0, df);
    let nc = delta / se;
    (1.0 - noncentral_t_cdf(crit, df, nc)) + noncentral_t_cdf(-crit, df, nc)
}

/// The effect a two-sided test at [`LEVEL`] detects with [`POWER`] (the minimum detectable
/// effect), by bisection on [`power`].
pub fn detectable(se: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 20.0 * se);
    for _ in 0..50 {
        let mid = (lo + hi) / 2.0;
        if power(mid, se, df) < POWER {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo + hi) / 2.0
}

/// A no-difference claim on effect `e` with margin δ.
pub fn equivalence(e: &Effect, margin: f64) -> Verdict {
    let d = e.interval;
    if d.lo > -margin && d.hi < margin {
        Verdict::Confirmed
    } else if d.lo > 0.0 || d.hi < 0.0 {
        Verdict::Contradicted
    } else if power(margin, e.se, e.df) >= POWER {
        Verdict::Consistent
    } else {
        Verdict::Inconclusive
    }
}

/// An order claim from its bootstrap share and whether it holds on the data.
pub fn order(share: f64, holds: bool) -> Verdict {
    if share >= LEVEL {
        Verdict::Confirmed
    } else if share <= 1.0 - LEVEL {
        Verdict::Contradicted
    } else if holds {
        Verdict::Consistent
    } else {
        Verdict::Inconclusive
    }
}

/// Wilson's 95 % score interval of a proportion `k / n`.
pub fn wilson(k: usize, n: usize) -> Interval {
    let z = Normal::new(0.0, 1.0)
        .map(|d| d.inverse_cdf(0.5 + LEVEL / 2.0))
        .unwrap_or(1.96);
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    Interval {
        estimate: p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
    }
}

/// One-way ANOVA of the groups' means: (F, p); `None` with fewer than 2 groups or no residual
/// degrees of freedom.
pub fn anova(groups: &[Vec<f64>]) -> Option<(f64, f64)> {
    let k = groups.len();
    let n: usize = groups.iter().map(Vec::len).sum();
    if k < 2 || n <= k {
        return None;
    }
    let all: Vec<f64> = groups.iter().flatten().copied().collect();
    let grand = mean(&all);
    let between: f64 = groups
        .iter()
        .map(|g| g.len() as f64 * (mean(g) - grand).powi(2))
        .sum();
    let within: f64 = groups
        .iter()
        .map(|g| {
            let m = mean(g);
            g.iter().map(|x| (x - m).powi(2)).sum::<f64>()
        })
        .sum();
    let (d1, d2) = ((k - 1) as f64, (n - k) as f64);
    let f = (between / d1) / (within / d2);
    let p = FisherSnedecor::new(d1, d2).ok()?.sf(f);
    Some((f, p))
}

/// Spearman's rank correlation of paired values (average ranks for ties).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 3 {
        return None;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let (mx, my) = (mean(&rx), mean(&ry));
    let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
    let r = cov / (vx * vy).sqrt();
    r.is_finite().then_some(r)
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut j = k;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[k]] {
            j += 1;
        }
        let avg = (k + j) as f64 / 2.0 + 1.0;
        for &i in &idx[k..=j] {
            r[i] = avg;
        }
        k = j + 1;
    }
    r
}

/// The 95 % interval of a correlation `r` over `n` pairs by Fisher's z (standard error
/// 1.06 / √(n − 3) for Spearman's ρ, Fieller et al. 1957; 1 / √(n − 3) for Pearson's r).
pub fn correlation_interval(r: f64, n: usize, spearman: bool) -> Option<Interval> {
    if n < 4 {
        return None;
    }
    let z = r.clamp(-0.999_999, 0.999_999).atanh();
    let se = if spearman { 1.06 } else { 1.0 } / ((n - 3) as f64).sqrt();
    let q = Normal::new(0.0, 1.0).ok()?.inverse_cdf(0.5 + LEVEL / 2.0);
    Some(Interval {
        estimate: r,
        lo: (z - q * se).tanh(),
        hi: (z + q * se).tanh(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_have_all_four_outcomes() {
        let i = |lo, hi| Interval {
            estimate: (lo + hi) / 2.0,
            lo,
            hi,
        };
        assert_eq!(level(i(23.0, 31.0), 22.0, 32.0), Verdict::Confirmed);
        assert_eq!(level(i(33.0, 40.0), 22.0, 32.0), Verdict::Contradicted);
        assert_eq!(level(i(10.0, 40.0), 22.0, 32.0), Verdict::Inconclusive);
        assert_eq!(level(i(28.0, 35.0), 22.0, 32.0), Verdict::Consistent);
    }

    #[test]
    fn the_t_interval_matches_the_hand_computed_one() {
        // n = 3, mean 30, sd 2: half-width t(0.975, 2) · 2/√3 = 4.302653 · 1.154701.
        let i = mean_interval(&[28.0, 30.0, 32.0]).unwrap();
        assert!((i.hi - 30.0 - 4.302_652_729_911_275 * 2.0 / 3f64.sqrt()).abs() < 1e-9);
        assert!(mean_interval(&[1.0]).is_none());
    }

    #[test]
    fn effects_match_scipy_ttest_ind() {
        // scipy.stats.ttest_ind([1,2,3,4],[3,4,5,6]): t = -2.1908902300206643, p = 0.07098765432098762
        let e = effect(&[1.0, 2.0, 3.0, 4.0], &[3.0, 4.0, 5.0, 6.0]).unwrap();
        assert!((e.interval.estimate + 2.0).abs() < 1e-12);
        assert!((e.interval.estimate / e.se + 2.190_890_230_020_664_3).abs() < 1e-9);
        assert!((e.p - 0.070_987_654_320_987_62).abs() < 1e-7, "{}", e.p);
        assert_eq!(e.df, 6.0);
        // One-sample (paired) form: mean 1, sd 1, n = 4: se 0.5, t = 2, df 3.
        let one = effect(&[0.0, 1.0, 1.0, 2.0], &[]).unwrap();
        assert!((one.se - 0.408_248_290_463_863).abs() < 1e-12);
        assert_eq!(one.df, 3.0);
    }

    #[test]
    fn differences_fail_when_the_effect_is_excluded() {
        let i = |lo: f64, hi: f64| Interval {
            estimate: (lo + hi) / 2.0,
            lo,
            hi,
        };
        assert_eq!(difference(i(2.0, 30.0), 10.0), Verdict::Confirmed);
        assert_eq!(difference(i(-8.0, 6.0), 10.0), Verdict::Contradicted);
        assert_eq!(difference(i(-30.0, -5.0), 10.0), Verdict::Contradicted);
        assert_eq!(difference(i(-5.0, 25.0), 10.0), Verdict::Consistent);
        assert_eq!(difference(i(-25.0, 15.0), 10.0), Verdict::Inconclusive);
    }

    #[test]
    fn power_and_detectable_effect_agree_with_each_other_and_with_known_values() {
        // scipy: 1 - nct.cdf(crit, df, nc) + nct.cdf(-crit, df, nc) at a 1-SD effect.
        // 10 vs 10 (se = √0.2, df 18): 0.5620066465861493; 3 vs 3 (df 4): 0.15879087000520123.
        let se = (0.2f64).sqrt();
        let p = power(1.0, se, 18.0);
        assert!((p - 0.562_006_646_586_149_3).abs() < 1e-6, "{p}");
        let p3 = power(1.0, (2.0f64 / 3.0).sqrt(), 4.0);
        assert!((p3 - 0.158_790_870_005_201_23).abs() < 1e-6, "{p3}");
        // df = 1 (a paired test of two agents) integrates too: scipy nct.cdf(1, 1, 0.5) =
        // 0.5927477364400293.
        assert!((noncentral_t_cdf(1.0, 1.0, 0.5) - 0.592_747_736_440_029_3).abs() < 1e-6);
        // The detectable effect has 80 % power, by construction.
        let mde = detectable(se, 18.0);
        assert!((power(mde, se, 18.0) - 0.8).abs() < 0.01);
    }

    #[test]
    fn equivalence_needs_the_interval_inside_the_margin() {
        let same: Vec<f64> = (0..10).map(|k| 50.0 + (k % 3) as f64).collect();
        let shifted: Vec<f64> = same.iter().map(|x| x + 0.5).collect();
        let e = effect(&shifted, &same).unwrap();
        assert_eq!(equivalence(&e, 10.0), Verdict::Confirmed);
        let far: Vec<f64> = same.iter().map(|x| x + 30.0).collect();
        assert_eq!(
            equivalence(&effect(&far, &same).unwrap(), 10.0),
            Verdict::Contradicted
        );
        // Noisy small samples: not equivalent, not significant, little power.
        let e = effect(&[10.0, 90.0, 50.0], &[20.0, 80.0, 40.0]).unwrap();
        assert_eq!(equivalence(&e, 10.0), Verdict::Inconclusive);
    }

    #[test]
    fn orders_by_bootstrap_share() {
        assert_eq!(order(0.99, true), Verdict::Confirmed);
        assert_eq!(order(0.01, false), Verdict::Contradicted);
        assert_eq!(order(0.7, true), Verdict::Consistent);
        assert_eq!(order(0.3, false), Verdict::Inconclusive);
        let a = vec![vec![1.0, 1.1, 0.9, 1.0], vec![2.0, 2.1, 1.9, 2.0]];
        let (s, holds) = bootstrap_share(&a, 7, |g| mean(&g[1]) > mean(&g[0])).unwrap();
        assert!(holds && s == 1.0);
        // The same seed gives the same resamples.
        let b1 = bootstrap(&a, 3, |g| mean(&g[0])).unwrap();
        let b2 = bootstrap(&a, 3, |g| mean(&g[0])).unwrap();
        assert_eq!(b1, b2);
        assert!(b1.lo >= 0.9 && b1.hi <= 1.1 && b1.lo < b1.hi);
    }

    #[test]
    fn wilson_matches_the_textbook_values() {
        // By the formula in float64 (Wilson 1927): 0 of 10 → [0, 0.27753], 5 of 10 → [0.23659, 0.76341].
        let w = wilson(0, 10);
        assert!(w.lo.abs() < 1e-12 && (w.hi - 0.277_532_799_862_889_2).abs() < 1e-9);
        let w = wilson(5, 10);
        assert!(
            (w.lo - 0.236_593_090_512_564).abs() < 1e-9
                && (w.hi - 0.763_406_909_487_436_1).abs() < 1e-9
        );
    }

    #[test]
    fn anova_and_spearman_match_scipy() {
        // scipy.stats.f_oneway([1,2,3],[2,3,4],[5,6,7]): F = 13.0, p = 0.006591796875
        let (f, p) = anova(&[
            vec![1.0, 2.0, 3.0],
            vec![2.0, 3.0, 4.0],
            vec![5.0, 6.0, 7.0],
        ])
        .unwrap();
        assert!(
            (f - 13.0).abs() < 1e-9 && (p - 0.006_591_796_875).abs() < 1e-7,
            "{p}"
        );
        // scipy.stats.spearmanr([1,2,3,4,5],[5,6,7,8,7]).statistic = 0.8207826816681233
        let r = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[5.0, 6.0, 7.0, 8.0, 7.0]).unwrap();
        assert!((r - 0.820_782_681_668_123_3).abs() < 1e-12);
        let i = correlation_interval(0.0, 10, false).unwrap();
        assert!((i.hi + i.lo).abs() < 1e-12 && i.hi > 0.6);
    }
}
