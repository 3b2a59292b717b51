//! Arena constants and the segment intersection used by both vision (rays) and movement (collisions).
//!
//! Everything is float64 and follows REFERENCE_SPEC §A.1/§A.5 operation by operation, because the
//! golden traces of the original environment are compared to 1e-6 and ties between walls are decided
//! by the first minimum.

use std::f64::consts::PI;

/// Side length of the square arena `[0, 300]²`.
pub const ARENA_SIZE: f64 = 300.0;
/// Centre of the arena (rim and centre starts face it; strategy features measure from it).
pub const ARENA_CENTRE: [f64; 2] = [ARENA_SIZE / 2.0, ARENA_SIZE / 2.0];
/// `‖(300, 300)‖`, the distance normaliser of the observation and of goal distance.
pub const MAX_LEN: f64 = 424.264_068_711_928_53;
/// Centre of the invisible platform (`[240, 260] × [60, 80]`).
pub const GOAL_CENTRE: [f64; 2] = [250.0, 70.0];
/// Lower-left corner of the platform.
pub const GOAL_CORNER: [f64; 2] = [240.0, 60.0];
/// Side of the square platform.
pub const GOAL_SIDE: f64 = 20.0;
/// Upper-right corner of the platform.
pub const GOAL_FAR_CORNER: [f64; 2] = [GOAL_CORNER[0] + GOAL_SIDE, GOAL_CORNER[1] + GOAL_SIDE];
/// Largest possible distance from the goal centre to an arena point, `‖(250, 230)‖` (RD normaliser).
pub const MAX_GOAL_DIST: f64 = 339.705_755_029_260_56;
/// Forward step length.
pub const SPEED: f64 = 10.0;
/// Turn angle per turn action, radians.
pub const TURN: f64 = 0.2;
/// Number of sight lines.
pub const NUM_RAYS: usize = 12;
/// Field of view of the ray fan, radians.
pub const FOV: f64 = 1.0;
/// Observation length: 12 colour codes then 12 distances.
pub const OBS_DIM: usize = 2 * NUM_RAYS;

/// Agent position and heading. The heading is kept as given until the first turn wraps it (§A.8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// `((θ + π) mod 2π) − π` with a floored modulo, as Python/NumPy compute it: the result lies in `[−π, π)`.
pub fn wrap(theta: f64) -> f64 {
    (theta + PI).rem_euclid(2.0 * PI) - PI
}

/// `(θ + 2π) mod 2π`, the heading in `[0, 2π)` that the auxiliary targets are defined on (§B.2).
pub fn heading_0_2pi(theta: f64) -> f64 {
    (theta + 2.0 * PI).rem_euclid(2.0 * PI)
}

/// A line segment `(x3, y3) → (x4, y4)` of the arena (wall face, poster face or platform edge).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub x3: f64,
    pub y3: f64,
    pub x4: f64,
    pub y4: f64,
}

impl Segment {
    pub const fn new(x3: f64, y3: f64, x4: f64, y4: f64) -> Self {
        Segment { x3, y3, x4, y4 }
    }
}

/// Which revision of the reference environment's intersection code to follow (§A.12).
///
/// The two agree to ≈1e-10 everywhere the agent can be; the choice matters only for bit-level
/// comparisons. The paper's runs used [`Revision::Training`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Revision {
    /// `training-rl-algo` [T], the code the paper's experiments ran: exact parallel test, ray length
    /// `MAX_LEN`, ray angles `(θ − 0.5) + i/12`, bonus discarded on wall bumps.
    #[default]
    Training,
    /// `ppo_aux` HEAD [C]: `+1e-8` in the denominators, ray length `MAX_LEN + 100`, `linspace` angles,
    /// bonus kept on wall bumps.
    PpoAux,
}

crate::named!(Revision, "a code revision" {
    Training => "training",
    PpoAux => "ppo_aux",
});
crate::named!(@serde Revision);

impl Revision {
    /// Length of a sight line.
    pub fn ray_length(self) -> f64 {
        match self {
            Revision::Training => MAX_LEN,
            Revision::PpoAux => MAX_LEN + 100.0,
        }
    }

    /// Offsets `φ_i − θ` of the 12 rays relative to the heading (ray 0 is the right-most).
    ///
    /// The fan starts at `θ − 0.5` and excludes its end point, so it is biased 1/24 rad to the right.
    pub fn ray_offsets(self) -> [f64; NUM_RAYS] {
        let mut offsets = [0.0; NUM_RAYS];
        let start = -FOV / 2.0;
        let step = match self {
            Revision::Training => FOV / NUM_RAYS as f64,
            Revision::PpoAux => ((start + FOV) - start) / NUM_RAYS as f64,
        };
        for (i, o) in offsets.iter_mut().enumerate() {
            *o = match self {
                Revision::Training => start + i as f64 * step,
                Revision::PpoAux => i as f64 * step + start,
            };
        }
        offsets
    }

    fn denominator_epsilon(self) -> f64 {
        match self {
            Revision::Training => 0.0,
            Revision::PpoAux => 1e-8,
        }
    }
}

/// Distance from `(x1, y1)` to where the segment `(x1, y1) → (x2, y2)` crosses `s`, or `+∞` if it does not.
///
/// Order of operations as REFERENCE_SPEC §A.5: the parameter `ua` runs along the moving segment,
/// `ub` along `s`; a hit needs both in `[0, 1]`. A NaN distance counts as no hit.
#[inline(always)]
pub fn intersect(x1: f64, y1: f64, x2: f64, y2: f64, s: &Segment, revision: Revision) -> f64 {
    let den =
        (s.y4 - s.y3) * (x2 - x1) - (s.x4 - s.x3) * (y2 - y1) + revision.denominator_epsilon();
    if den == 0.0 {
        return f64::INFINITY;
    }
    let ua_num = (s.x4 - s.x3) * (y1 - s.y3) - (s.y4 - s.y3) * (x1 - s.x3);
    if !may_be_unit(ua_num, den) {
        return f64::INFINITY;
    }
    let ua = ua_num / den;
    let ub_num = (x2 - x1) * (y1 - s.y3) - (y2 - y1) * (x1 - s.x3);
    if !(0.0..=1.0).contains(&ua) || !may_be_unit(ub_num, den) {
        return f64::INFINITY;
    }
    let ub = ub_num / den;
    if !(0.0..=1.0).contains(&ub) {
        return f64::INFINITY;
    }
    let hx = x1 + ua * (x2 - x1);
    let hy = y1 + ua * (y2 - y1);
    let dx = hx - x1;
    let dy = hy - y1;
    let d = (dx * dx + dy * dy).sqrt();
    if d.is_nan() {
        f64::INFINITY
    } else {
        d
    }
}

/// Whether `num / den` (`den ≠ 0`) can round into `[0, 1]`: `false` only where it cannot, so that
/// [`intersect`] skips a division whose quotient it would reject and returns what it would have.
/// A nonzero `num` of the opposite sign gives a negative quotient (it never rounds to `−0.0`: a
/// nonzero difference of these products of arena coordinates is far above the underflow range);
/// `|num| > 2|den|` gives one of 2 or more. A NaN is no reason to skip (the quotient's range test
/// rejects it).
#[inline(always)]
fn may_be_unit(num: f64, den: f64) -> bool {
    let opposite = (num < 0.0 && den > 0.0) || (num > 0.0 && den < 0.0);
    !(opposite || num.abs() > 2.0 * den.abs())
}

/// [`intersect`] of four rays from one origin `(x1, y1)` to the ends `(x2, y2)`, one to an f64
/// lane, against one segment: the same operations lane by lane. Both quotients are always
/// computed; their range tests reject what the scalar code's skipped divisions would have, and
/// a zero denominator gives an infinite or NaN quotient that they reject too, so each lane's
/// distance is the scalar one bit for bit (`four_lane_intersect_is_the_scalar_one`).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn intersect4(
    x1: f64,
    y1: f64,
    x2: std::arch::x86_64::__m256d,
    y2: std::arch::x86_64::__m256d,
    s: &Segment,
    revision: Revision,
) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_and_pd, _mm256_blendv_pd, _mm256_cmp_pd, _mm256_div_pd,
        _mm256_mul_pd, _mm256_set1_pd, _mm256_sqrt_pd, _mm256_sub_pd, _CMP_GE_OQ, _CMP_LE_OQ,
        _CMP_ORD_Q,
    };
    let (vx1, vy1) = (_mm256_set1_pd(x1), _mm256_set1_pd(y1));
    let (dx, dy) = (_mm256_sub_pd(x2, vx1), _mm256_sub_pd(y2, vy1));
    let den = _mm256_add_pd(
        _mm256_sub_pd(
            _mm256_mul_pd(_mm256_set1_pd(s.y4 - s.y3), dx),
            _mm256_mul_pd(_mm256_set1_pd(s.x4 - s.x3), dy),
        ),
        _mm256_set1_pd(revision.denominator_epsilon()),
    );
    let (oy, ox) = (y1 - s.y3, x1 - s.x3);
    let ua_num = _mm256_set1_pd((s.x4 - s.x3) * oy - (s.y4 - s.y3) * ox);
    let ub_num = _mm256_sub_pd(
        _mm256_mul_pd(dx, _mm256_set1_pd(oy)),
        _mm256_mul_pd(dy, _mm256_set1_pd(ox)),
    );
    let ua = _mm256_div_pd(ua_num, den);
    let ub = _mm256_div_pd(ub_num, den);
    let (zero, one) = (_mm256_set1_pd(0.0), _mm256_set1_pd(1.0));
    let unit = |q| {
        _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(q, zero),
            _mm256_cmp_pd::<_CMP_LE_OQ>(q, one),
        )
    };
    let hit = _mm256_and_pd(unit(ua), unit(ub));
    let hx = _mm256_sub_pd(_mm256_add_pd(vx1, _mm256_mul_pd(ua, dx)), vx1);
    let hy = _mm256_sub_pd(_mm256_add_pd(vy1, _mm256_mul_pd(ua, dy)), vy1);
    let d = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(hx, hx), _mm256_mul_pd(hy, hy)));
    let keep = _mm256_and_pd(hit, _mm256_cmp_pd::<_CMP_ORD_Q>(d, d));
    _mm256_blendv_pd(_mm256_set1_pd(f64::INFINITY), d, keep)
}

/// Index and distance of the nearest segment hit by `(x1, y1) → (x2, y2)`; the first index wins ties.
#[inline(always)]
pub fn nearest_hit(
    x1: f64,
    y1: f64,
    x2: f64,
    y2: f64,
    segments: &[Segment],
    revision: Revision,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (k, s) in segments.iter().enumerate() {
        let d = intersect(x1, y1, x2, y2, s, revision);
        if d.is_finite() && best.is_none_or(|(_, b)| d < b) {
            best = Some((k, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`intersect`] as REFERENCE_SPEC §A.5 writes it: both quotients, then the range tests.
    fn intersect_spec(x1: f64, y1: f64, x2: f64, y2: f64, s: &Segment, revision: Revision) -> f64 {
        let den =
            (s.y4 - s.y3) * (x2 - x1) - (s.x4 - s.x3) * (y2 - y1) + revision.denominator_epsilon();
        if den == 0.0 {
            return f64::INFINITY;
        }
        let ua = ((s.x4 - s.x3) * (y1 - s.y3) - (s.y4 - s.y3) * (x1 - s.x3)) / den;
        let ub = ((x2 - x1) * (y1 - s.y3) - (y2 - y1) * (x1 - s.x3)) / den;
        if !((0.0..=1.0).contains(&ua) && (0.0..=1.0).contains(&ub)) {
            return f64::INFINITY;
        }
        let (hx, hy) = (x1 + ua * (x2 - x1), y1 + ua * (y2 - y1));
        let d = ((hx - x1) * (hx - x1) + (hy - y1) * (hy - y1)).sqrt();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }

    /// Skipping the divisions `may_be_unit` rules out changes no distance: random rays from inside
    /// the arena against random segments, and segments that start at the ray's end, end at its
    /// start or run along it (quotients of exactly 0 and 1, zero numerators), bit for bit.
    #[test]
    fn skipped_divisions_change_no_distance() {
        let mut rng = crate::maze::rng::FastRng::new(7);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let mut hits = 0;
        for k in 0..200_000 {
            let (x1, y1) = (u(0.0, 300.0), u(0.0, 300.0));
            let (theta, len) = (u(-PI, PI), u(0.0, 500.0));
            let (x2, y2) = (x1 + len * theta.cos(), y1 + len * theta.sin());
            let seg = match k % 4 {
                0 => Segment::new(u(0.0, 300.0), u(0.0, 300.0), u(0.0, 300.0), u(0.0, 300.0)),
                1 => Segment::new(x2, y2, u(0.0, 300.0), u(0.0, 300.0)),
                2 => Segment::new(u(0.0, 300.0), u(0.0, 300.0), x1, y1),
                _ => Segment::new(x1, y1, x2, y2),
            };
            for rev in [Revision::Training, Revision::PpoAux] {
                let (a, b) = (
                    intersect(x1, y1, x2, y2, &seg, rev),
                    intersect_spec(x1, y1, x2, y2, &seg, rev),
                );
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "ray ({x1}, {y1}) → ({x2}, {y2}), {seg:?}"
                );
                hits += usize::from(a.is_finite());
            }
        }
        assert!(hits > 50_000, "the cases must include hits ({hits})");
    }

    /// [`intersect4`] against [`intersect`], bit for bit: random origins and segments, each with
    /// four ends (a random one, the segment's two end points and the origin itself: quotients of
    /// exactly 0 and 1, zero denominators), and rays along the segment.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn four_lane_intersect_is_the_scalar_one() {
        use std::arch::x86_64::{_mm256_loadu_pd, _mm256_storeu_pd};
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = crate::maze::rng::FastRng::new(11);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let (mut hits, mut misses) = (0, 0);
        for k in 0..100_000 {
            let (x1, y1) = (u(0.0, 300.0), u(0.0, 300.0));
            let (theta, len) = (u(-PI, PI), u(0.0, 500.0));
            let seg = if k % 5 == 0 {
                Segment::new(x1, y1, x1 + len * theta.cos(), y1 + len * theta.sin())
            } else {
                Segment::new(u(0.0, 300.0), u(0.0, 300.0), u(0.0, 300.0), u(0.0, 300.0))
            };
            let xs = [x1 + len * theta.cos(), seg.x3, seg.x4, x1];
            let ys = [y1 + len * theta.sin(), seg.y3, seg.y4, y1];
            for rev in [Revision::Training, Revision::PpoAux] {
                let mut got = [0.0; 4];
                // SAFETY: AVX2 was detected above; the arrays hold four lanes.
                unsafe {
                    let d = intersect4(
                        x1,
                        y1,
                        _mm256_loadu_pd(xs.as_ptr()),
                        _mm256_loadu_pd(ys.as_ptr()),
                        &seg,
                        rev,
                    );
                    _mm256_storeu_pd(got.as_mut_ptr(), d);
                }
                for lane in 0..4 {
                    let want = intersect(x1, y1, xs[lane], ys[lane], &seg, rev);
                    assert_eq!(
                        got[lane].to_bits(),
                        want.to_bits(),
                        "lane {lane}: ray ({x1}, {y1}) → ({}, {}), {seg:?}, {rev:?}",
                        xs[lane],
                        ys[lane]
                    );
                    if want.is_finite() {
                        hits += 1;
                    } else {
                        misses += 1;
                    }
                }
            }
        }
        assert!(
            hits > 100_000 && misses > 100_000,
            "{hits} hits, {misses} misses"
        );
    }

    #[test]
    fn max_len_is_the_arena_diagonal() {
        assert_eq!(MAX_LEN, (180_000.0f64).sqrt());
        assert_eq!(MAX_GOAL_DIST, (250.0f64 * 250.0 + 230.0 * 230.0).sqrt());
    }

    #[test]
    fn wrap_lands_in_half_open_interval() {
        assert_eq!(wrap(0.0), 0.0);
        assert_eq!(wrap(PI), -PI);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap(-PI - 0.2) - (PI - 0.2)).abs() < 1e-15);
        assert!((wrap(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-15);
        for k in -50..50 {
            let w = wrap(k as f64 * 0.37);
            assert!((-PI..PI).contains(&w), "{w}");
        }
    }

    #[test]
    fn perpendicular_hit_has_exact_distance() {
        let wall = Segment::new(1.0, 0.0, 1.0, 300.0);
        let d = intersect(
            50.0,
            150.0,
            50.0 - MAX_LEN,
            150.0,
            &wall,
            Revision::Training,
        );
        assert!((d - 49.0).abs() < 1e-12, "{d}");
    }

    #[test]
    fn parallel_ray_misses_under_both_revisions() {
        let south = Segment::new(0.0, 1.0, 300.0, 1.0);
        for rev in [Revision::Training, Revision::PpoAux] {
            let d = intersect(50.0, 150.0, 50.0 + MAX_LEN, 150.0, &south, rev);
            assert_eq!(d, f64::INFINITY);
        }
    }

    #[test]
    fn segment_end_points_are_inclusive() {
        let poster = Segment::new(125.0, 298.0, 175.0, 298.0);
        assert_eq!(
            intersect(125.0, 150.0, 125.0, 400.0, &poster, Revision::Training),
            148.0
        );
        assert_eq!(
            intersect(175.0, 150.0, 175.0, 400.0, &poster, Revision::Training),
            148.0
        );
        assert_eq!(
            intersect(
                175.000_001,
                150.0,
                175.000_001,
                400.0,
                &poster,
                Revision::Training
            ),
            f64::INFINITY
        );
    }

    #[test]
    fn short_segment_does_not_reach() {
        let wall = Segment::new(1.0, 0.0, 1.0, 300.0);
        assert_eq!(
            intersect(20.0, 150.0, 10.0, 150.0, &wall, Revision::Training),
            f64::INFINITY
        );
        assert_eq!(
            intersect(11.0, 150.0, 1.0, 150.0, &wall, Revision::Training),
            10.0
        );
    }

    #[test]
    fn nearest_hit_prefers_first_index_on_ties() {
        let a = Segment::new(10.0, -5.0, 10.0, 5.0);
        let b = Segment::new(10.0, -1.0, 10.0, 1.0);
        assert_eq!(
            nearest_hit(0.0, 0.0, 20.0, 0.0, &[a, b], Revision::Training),
            Some((0, 10.0))
        );
        assert_eq!(
            nearest_hit(0.0, 0.0, 20.0, 0.0, &[b, a], Revision::Training),
            Some((0, 10.0))
        );
        assert_eq!(
            nearest_hit(0.0, 0.0, -20.0, 0.0, &[a, b], Revision::Training),
            None
        );
    }

    #[test]
    fn ray_fan_is_biased_to_the_right() {
        for rev in [Revision::Training, Revision::PpoAux] {
            let o = rev.ray_offsets();
            assert_eq!(o[0], -0.5);
            assert!((o[6]).abs() < 1e-15);
            assert!((o[11] - (0.5 - 1.0 / 12.0)).abs() < 1e-15);
        }
    }
}
