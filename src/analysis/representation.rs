//! Spatial and direction representations of single units (§I): activation maps over the arena and
//! over headings, the paper's spatial score (§I.3) and direction score (§I.5), and two scores a
//! neuroscientist reads more easily, Skaggs spatial information and the mean vector length of the
//! direction tuning.
//!
//! Everything here is pure: a [`Samples`] set holds, per time step, the pose and every unit's
//! activation; the stage and `mwm-pipe tool score` build it from tables.
//!
//! What a **constant unit** (every activation equal) gets: its maps are 0 everywhere and all four
//! scores are 0. Its maps have no variation, so §I.3's score would divide 0 by 0; 0 marks it
//! (a non-constant unit's spatial score is at least 0.01, because the `i = j` terms count).

use std::collections::HashMap;
use std::f64::consts::PI;

/// Grid points per axis of a spatial map (§I.2): centres 5, 15, …, 295.
pub const GRID: usize = 30;
/// Grid spacing in arena units.
pub const SPACING: f64 = 10.0;
/// Cells of a spatial map; cell `iy · 30 + ix` is the point `(5 + 10·ix, 5 + 10·iy)`.
pub const CELLS: usize = GRID * GRID;
/// Angles of a direction map (§I.4): `φ_k = −π + 2πk/100`.
pub const ANGLES: usize = 100;
/// σ of the exponential map kernel, arena units (§I.2, the paper's text).
pub const MAP_SIGMA: f64 = 20.0;
/// σ of the truncated Gaussian map kernel, arena units (the `gaussian_smooth` default of the script
/// that computed the paper's heatmaps, training-rl-algo `write_and_test/run_checkpoint_analysis.py`).
pub const GAUSSIAN_MAP_SIGMA: f64 = 10.0;
/// The truncated Gaussian kernel keeps only samples with weight above this (that script's `g > 0.1`:
/// with σ = 10, samples closer than ≈21.5).
pub const GAUSSIAN_THRESHOLD: f64 = 0.1;
/// σ of the spatial score's kernel, arena units (§I.3).
pub const SCORE_SIGMA: f64 = 50.0;
/// σ of the angle-sorted Gaussian smoothing, in samples (§I.4, scipy `gaussian_filter1d`).
pub const SMOOTH_SIGMA: f64 = 3.0;

/// The coordinates of spatial-map cell `cell`.
pub fn cell_point(cell: usize) -> (f64, f64) {
    let (ix, iy) = (cell % GRID, cell / GRID);
    (
        SPACING / 2.0 + SPACING * ix as f64,
        SPACING / 2.0 + SPACING * iy as f64,
    )
}

/// Angle `k` of a direction map.
pub fn angle(k: usize) -> f64 {
    -PI + 2.0 * PI * k as f64 / ANGLES as f64
}

/// One set of time steps (a start set's episodes, or any pooled table): poses, and per unit one
/// activation per step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Radians, any range (wrapped to `[−π, π)` where needed).
    pub heading: Vec<f64>,
    /// `units[u][j]`: unit `u`'s activation at step `j`.
    pub units: Vec<Vec<f64>>,
}

impl Samples {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// How a spatial map averages activations (§I.2's ambiguity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SpatialNorm {
    /// `a_i = Σ_j z_j g_ij / Σ_j g_ij`: a weighted average, what the paper's maps show (±1 scale).
    #[default]
    Weighted,
    /// `a_i = (1/N) Σ_j z_j g_ij`: the paper's formula taken literally.
    Literal,
}

/// The kernel `g` of a spatial map (§I.2 and its code note).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpatialKernel {
    /// `g = e^{−d/σ}` over every sample: the paper's text (σ = [`MAP_SIGMA`]).
    Exponential { sigma: f64 },
    /// `g = e^{−d²/(2σ²)}` over only the samples with `g >` [`GAUSSIAN_THRESHOLD`]; a grid point
    /// with no such sample is 0 before mean subtraction, i.e. it reads as activation 0 (the
    /// script's `gaussian_smooth`, σ = [`GAUSSIAN_MAP_SIGMA`]).
    GaussianTruncated { sigma: f64 },
}

impl SpatialKernel {
    /// `g` at distance `d`, or `None` for a sample the kernel leaves out.
    fn weight(self, d: f64) -> Option<f64> {
        match self {
            SpatialKernel::Exponential { sigma } => Some((-d / sigma).exp()),
            SpatialKernel::GaussianTruncated { sigma } => {
                // Written as the script does (`exp(-dists**2 / (2*sigma**2))` on `dists = sqrt(…)`),
                // so a sample on the threshold is kept or dropped the same way.
                let g = (-(d * d) / (2.0 * sigma * sigma)).exp();
                (g > GAUSSIAN_THRESHOLD).then_some(g)
            }
        }
    }

    /// The kernel's σ when none is given.
    pub fn own_sigma(self) -> f64 {
        match self {
            SpatialKernel::Exponential { .. } => MAP_SIGMA,
            SpatialKernel::GaussianTruncated { .. } => GAUSSIAN_MAP_SIGMA,
        }
    }

    /// Beyond this distance the kernel keeps no sample (a loose bound: [`Self::weight`] decides).
    fn reach(self) -> f64 {
        match self {
            SpatialKernel::Exponential { .. } => f64::INFINITY,
            SpatialKernel::GaussianTruncated { sigma } => {
                sigma * (-2.0 * GAUSSIAN_THRESHOLD.ln()).sqrt() * (1.0 + 1e-9)
            }
        }
    }
}

/// The param's name and σ, e.g. `gaussian_truncated σ=10`.
impl std::fmt::Display for SpatialKernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpatialKernel::Exponential { sigma } => write!(f, "exponential σ={sigma}"),
            SpatialKernel::GaussianTruncated { sigma } => {
                write!(f, "gaussian_truncated σ={sigma}")
            }
        }
    }
}

/// How a direction map is made (§I.4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DirectionMethod {
    /// Samples sorted by heading, tiled three times, Gaussian-smoothed (σ = 3 samples, reflect),
    /// middle copy interpolated at the 100 angles: the most probable original.
    #[default]
    Smoothed,
    /// The spatial kernel's analogue on angles: `Σ w_j e^{−|Δ|/σ} / Σ e^{−|Δ|/σ}`, `|Δ|` the
    /// circular distance, σ in radians.
    Kernel { sigma: f64 },
}

/// Per unit: the mean-subtracted spatial map (900 values) and the direction map (100 values).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitMaps {
    pub spatial: Vec<f64>,
    pub direction: Vec<f64>,
}

/// The four scores of one unit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UnitScores {
    /// §I.3, on the paper's ÷100 scale.
    pub spatial_score: f64,
    /// §I.5: `(R⁺ + R⁻)/2` of the direction map.
    pub direction_score: f64,
    /// Skaggs information, bits per unit of (shifted) activity; see [`spatial_information`].
    pub spatial_info: f64,
    /// Mean vector length of the direction map shifted to be non-negative; see [`mvl`].
    pub mvl: f64,
}

/// Whether every activation of `z` is the same value.
fn is_constant(z: &[f64]) -> bool {
    z.windows(2).all(|w| w[0] == w[1])
}

/// Spatial maps of every unit of `s` (not yet mean-subtracted), sharing the kernel weights. A grid
/// point the kernel gives no sample is 0.
///
/// Poses repeat a lot (turning in place, pressing against a wall), so identical positions are
/// merged first: their activations summed and counted, which gives the same sums in less time.
pub fn spatial_maps(s: &Samples, norm: SpatialNorm, kernel: SpatialKernel) -> Vec<Vec<f64>> {
    let mut index: HashMap<(u64, u64), usize> = HashMap::new();
    let (mut px, mut py, mut count) = (Vec::new(), Vec::new(), Vec::<f64>::new());
    let mut owner = Vec::with_capacity(s.len());
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let k = *index.entry((x.to_bits(), y.to_bits())).or_insert_with(|| {
            px.push(x);
            py.push(y);
            count.push(0.0);
            px.len() - 1
        });
        count[k] += 1.0;
        owner.push(k);
    }
    // Position-major sums (`sums[p · units + u]`), so the per-cell loop accumulates all units at
    // once in independent lanes instead of one long dependent sum per unit.
    let units = s.units.len();
    let mut sums = vec![0.0; px.len() * units];
    for (u, z) in s.units.iter().enumerate() {
        for (&k, &zj) in owner.iter().zip(z) {
            sums[k * units + u] += zj;
        }
    }
    let n = s.len() as f64;
    let reach = kernel.reach();
    let mut maps = vec![vec![0.0; CELLS]; units];
    let mut acc = vec![0.0; units];
    for cell in 0..CELLS {
        let (cx, cy) = cell_point(cell);
        let mut gsum = 0.0;
        acc.iter_mut().for_each(|a| *a = 0.0);
        for (((&x, &y), &c), row) in px
            .iter()
            .zip(&py)
            .zip(&count)
            .zip(sums.chunks_exact(units.max(1)))
        {
            if (x - cx).abs() > reach || (y - cy).abs() > reach {
                continue;
            }
            let Some(g) = kernel.weight(((x - cx).powi(2) + (y - cy).powi(2)).sqrt()) else {
                continue;
            };
            gsum += g * c;
            for (a, &v) in acc.iter_mut().zip(row) {
                *a += g * v;
            }
        }
        if gsum == 0.0 {
            continue;
        }
        let denom = match norm {
            SpatialNorm::Weighted => gsum,
            SpatialNorm::Literal => n,
        };
        for (map, a) in maps.iter_mut().zip(&acc) {
            map[cell] = a / denom;
        }
    }
    maps
}

/// `map − mean(map)`.
pub fn mean_subtracted(map: &[f64]) -> Vec<f64> {
    let mean = map.iter().sum::<f64>() / map.len() as f64;
    map.iter().map(|v| v - mean).collect()
}

/// Heading in `[−π, π)`.
fn wrap(theta: f64) -> f64 {
    crate::maze::geometry::wrap(theta)
}

/// scipy's `gaussian_filter1d(v, sigma, mode='reflect', truncate=4.0)`.
pub fn gaussian_filter1d(v: &[f64], sigma: f64) -> Vec<f64> {
    let radius = (4.0 * sigma + 0.5) as i64;
    let mut w: Vec<f64> = (-radius..=radius)
        .map(|x| (-0.5 / (sigma * sigma) * (x * x) as f64).exp())
        .collect();
    let total: f64 = w.iter().sum();
    w.iter_mut().for_each(|x| *x /= total);
    let n = v.len() as i64;
    // 'reflect' (half-sample symmetric): … b a | a b c d | d c …, repeated with period 2n.
    let at = |i: i64| -> f64 {
        let m = i.rem_euclid(2 * n);
        v[if m < n { m } else { 2 * n - 1 - m } as usize]
    };
    (0..n)
        .map(|i| {
            w.iter()
                .enumerate()
                .map(|(k, wk)| wk * at(i + k as i64 - radius))
                .sum()
        })
        .collect()
}

/// The middle third of `gaussian_filter1d([v, v, v], σ = 3)`. When `v` is longer than the
/// kernel's radius the middle third never reaches the reflected ends, so it is a circular
/// convolution of `v` (computed directly, a third of the work); shorter inputs take the full path.
fn smooth_middle_copy(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let radius = (4.0 * SMOOTH_SIGMA + 0.5) as usize;
    if n <= radius {
        let tiled: Vec<f64> = v.iter().chain(v).chain(v).copied().collect();
        return gaussian_filter1d(&tiled, SMOOTH_SIGMA)[n..2 * n].to_vec();
    }
    let mut w: Vec<f64> = (0..=2 * radius)
        .map(|k| {
            let x = k as f64 - radius as f64;
            (-0.5 / (SMOOTH_SIGMA * SMOOTH_SIGMA) * x * x).exp()
        })
        .collect();
    let total: f64 = w.iter().sum();
    w.iter_mut().for_each(|x| *x /= total);
    let ext: Vec<f64> = v[n - radius..]
        .iter()
        .chain(v)
        .chain(&v[..radius])
        .copied()
        .collect();
    (0..n)
        .map(|i| w.iter().zip(&ext[i..]).map(|(a, b)| a * b).sum())
        .collect()
}

/// numpy's `interp(x, xp, fp)` for increasing (possibly repeated) `xp`: end values outside.
fn interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    let last = xp.len() - 1;
    if x < xp[0] {
        return fp[0];
    }
    if x >= xp[last] {
        return fp[last];
    }
    let j = xp.partition_point(|&t| t <= x) - 1;
    let slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    slope * (x - xp[j]) + fp[j]
}

/// Direction map of one unit (§I.4) from its activations `z` at `heading`s.
///
/// The smoothed method sorts samples by heading, ties in sample order (a stable sort: the
/// original's sort order among equal headings is not recorded).
pub fn direction_map(z: &[f64], heading: &[f64], method: DirectionMethod) -> Vec<f64> {
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let w: Vec<f64> = z.iter().map(|v| v - mean).collect();
    let theta: Vec<f64> = heading.iter().map(|&t| wrap(t)).collect();
    match method {
        DirectionMethod::Smoothed => {
            let mut order: Vec<usize> = (0..w.len()).collect();
            order.sort_by(|&a, &b| theta[a].total_cmp(&theta[b]));
            let ts: Vec<f64> = order.iter().map(|&j| theta[j]).collect();
            let ws: Vec<f64> = order.iter().map(|&j| w[j]).collect();
            let mid = smooth_middle_copy(&ws);
            (0..ANGLES).map(|k| interp(angle(k), &ts, &mid)).collect()
        }
        DirectionMethod::Kernel { sigma } => (0..ANGLES)
            .map(|k| {
                let phi = angle(k);
                let (mut num, mut den) = (0.0, 0.0);
                for (&wj, &tj) in w.iter().zip(&theta) {
                    let d = wrap(tj - phi).abs();
                    let g = (-d / sigma).exp();
                    num += wj * g;
                    den += g;
                }
                num / den
            })
            .collect(),
    }
}

/// `exp(−10·‖(dx, dy)‖ / 50)` for grid offsets `dx, dy ∈ 0..30`.
fn score_kernel() -> Vec<f64> {
    let mut k = vec![0.0; CELLS];
    for dy in 0..GRID {
        for dx in 0..GRID {
            let d = SPACING * ((dx * dx + dy * dy) as f64).sqrt();
            k[dy * GRID + dx] = (-d / SCORE_SIGMA).exp();
        }
    }
    k
}

/// §I.3's spatial score of a spatial map (its mean is subtracted here):
/// `S = (S₊ + S₋) / Σ ã² / 100`, with `S₊ = Σ_{i,j∈P} e^{−d_ij/50} ã_i ã_j` over the positive
/// cells, `S₋` likewise over the negative cells with `|ã|`, the `i = j` terms included.
/// 0 for a map without variation (see the module docs).
pub fn spatial_score(map: &[f64]) -> f64 {
    let a = mean_subtracted(map);
    let energy: f64 = a.iter().map(|v| v * v).sum();
    // A flat map (up to rounding: e.g. a pure head-direction unit over uniform headings).
    let scale = map.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if a.iter()
        .all(|v| v.abs() <= 1e-12 * scale.max(f64::MIN_POSITIVE))
    {
        return 0.0;
    }
    let k = score_kernel();
    let sign_part = |positive: bool| -> f64 {
        let cells: Vec<(usize, usize, f64)> = a
            .iter()
            .enumerate()
            .filter(|(_, &v)| if positive { v > 0.0 } else { v < 0.0 })
            .map(|(i, &v)| (i % GRID, i / GRID, v.abs()))
            .collect();
        let mut s = 0.0;
        for &(ix, iy, vi) in &cells {
            let mut row = 0.0;
            for &(jx, jy, vj) in &cells {
                row += k[iy.abs_diff(jy) * GRID + ix.abs_diff(jx)] * vj;
            }
            s += vi * row;
        }
        s
    };
    (sign_part(true) + sign_part(false)) / energy / 100.0
}

/// Mean resultant length of non-negative weights `w` at the map's angles (0 if they sum to 0).
fn resultant(w: impl Iterator<Item = f64>) -> f64 {
    let (mut c, mut s, mut total) = (0.0, 0.0, 0.0);
    for (k, wk) in w.enumerate() {
        let phi = angle(k);
        c += wk * phi.cos();
        s += wk * phi.sin();
        total += wk;
    }
    if total == 0.0 {
        0.0
    } else {
        (c * c + s * s).sqrt() / total
    }
}

/// §I.5's direction score of a direction map: `(R⁺ + R⁻)/2`, the mean resultant lengths of its
/// positive and of its negative part.
pub fn direction_score(map: &[f64]) -> f64 {
    let plus = resultant(map.iter().map(|&w| w.max(0.0)));
    let minus = resultant(map.iter().map(|&w| -(w.min(0.0))));
    (plus + minus) / 2.0
}

/// The resultant of the positive (or the negative) part of a direction map ([`ANGLES`] values) as an
/// arrow (Fig. 14A):
/// `(length, angle)`, the length R⁺ (or R⁻) of §I.5 and the angle pointing where those values
/// concentrate (for the negative part too: its weights and their sum are both negative).
/// Non-finite values (cells a map lacks) are skipped; `(0, 0)` when the part is empty.
pub fn resultant_arrow(map: &[f64], positive: bool) -> (f64, f64) {
    let (mut sx, mut sy, mut sum) = (0.0, 0.0, 0.0);
    for (k, &v) in map.iter().enumerate() {
        let w = if positive { v.max(0.0) } else { v.min(0.0) };
        if !w.is_finite() {
            continue;
        }
        let phi = angle(k);
        sx += w * phi.cos();
        sy += w * phi.sin();
        sum += w;
    }
    if sum == 0.0 {
        return (0.0, 0.0);
    }
    (
        (sx * sx + sy * sy).sqrt() / sum.abs(),
        (sy / sum).atan2(sx / sum),
    )
}

/// Mean vector length of the direction tuning: the direction map shifted so its minimum is 0
/// (a firing-rate-like curve), then `|Σ r_k e^{iφ_k}| / Σ r_k`. A uniform tuning gives 0, a
/// single-angle peak 1.
pub fn mvl(map: &[f64]) -> f64 {
    let min = map.iter().copied().fold(f64::INFINITY, f64::min);
    resultant(map.iter().map(|&w| w - min))
}

/// Skaggs et al. (1993) spatial information, `Σ_i p_i (λ_i/λ) log₂(λ_i/λ)`, over the 30×30 bins
/// of 10 × 10 units (positions outside the arena go to the nearest bin). Activations are shifted
/// by the unit's minimum so the least active step is 0 (tanh units can be negative; a rate must
/// not be): λ_i is the mean shifted activation in bin `i`, `p_i` the share of steps in it, and λ
/// the overall mean. In bits per unit of shifted activity; 0 when λ = 0.
pub fn spatial_information(x: &[f64], y: &[f64], z: &[f64]) -> f64 {
    let min = z.iter().copied().fold(f64::INFINITY, f64::min);
    let bin = |v: f64| ((v / SPACING).floor().max(0.0) as usize).min(GRID - 1);
    let (mut sum, mut count) = (vec![0.0; CELLS], vec![0usize; CELLS]);
    for ((&xj, &yj), &zj) in x.iter().zip(y).zip(z) {
        let b = bin(yj) * GRID + bin(xj);
        sum[b] += zj - min;
        count[b] += 1;
    }
    let n = z.len() as f64;
    let mean = sum.iter().sum::<f64>() / n;
    if mean.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return 0.0;
    }
    sum.iter()
        .zip(&count)
        .filter(|(&s, &c)| c > 0 && s > 0.0)
        .map(|(&s, &c)| {
            let rate = s / c as f64 / mean;
            c as f64 / n * rate * rate.log2()
        })
        .sum()
}

/// How the maps of several start sets (the rim and the random starts) become one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Each set's map made separately, then the maps averaged (the original's spatial maps, §I.2).
    Average,
    /// All sets' steps in one map (what the paper's text describes).
    Pooled,
}

/// How maps are made and combined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapOptions {
    pub spatial: SpatialNorm,
    pub kernel: SpatialKernel,
    pub spatial_combine: Combine,
    pub direction: DirectionMethod,
    pub direction_combine: Combine,
}

/// The names of map options as params and flags spell them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapNames<'a> {
    /// weighted | literal.
    pub spatial_map: &'a str,
    /// exponential | gaussian_truncated.
    pub spatial_kernel: &'a str,
    /// Arena units; `None` = the kernel's own σ.
    pub spatial_sigma: Option<f64>,
    /// average | pooled, for the spatial maps.
    pub combine: &'a str,
    /// smoothed | kernel.
    pub direction_map: &'a str,
    /// Radians, with `direction_map: kernel`.
    pub direction_sigma: f64,
    /// average | pooled, for the direction maps.
    pub direction_combine: &'a str,
}

/// The defaults, chosen by how close each choice lands on the paper's scores (§K.7) and how far
/// it sets them from noise (docs/representation.md, "Choosing the kernel and the combining").
impl Default for MapNames<'static> {
    fn default() -> Self {
        MapNames {
            spatial_map: "weighted",
            spatial_kernel: "gaussian_truncated",
            spatial_sigma: None,
            combine: "average",
            direction_map: "smoothed",
            direction_sigma: 0.2,
            direction_combine: "pooled",
        }
    }
}

/// A map option that is not one: which param (a field name of [`MapNames`]) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct MapOptionError {
    pub param: &'static str,
    pub message: String,
}

impl MapOptions {
    pub fn parse(names: &MapNames) -> Result<MapOptions, MapOptionError> {
        let fail = |param, message| Err(MapOptionError { param, message });
        let spatial = match names.spatial_map {
            "weighted" => SpatialNorm::Weighted,
            "literal" => SpatialNorm::Literal,
            other => {
                return fail(
                    "spatial_map",
                    format!("spatial map `{other}` is not weighted (Σzg/Σg, the default) or literal ((1/N)Σzg)"),
                )
            }
        };
        if let Some(s) = names.spatial_sigma.filter(|s| !(s.is_finite() && *s > 0.0)) {
            return fail(
                "spatial_sigma",
                format!("spatial kernel σ must be a positive number of arena units, got {s}"),
            );
        }
        let kernel = match names.spatial_kernel {
            "exponential" => SpatialKernel::Exponential {
                sigma: names.spatial_sigma.unwrap_or(MAP_SIGMA),
            },
            "gaussian_truncated" => SpatialKernel::GaussianTruncated {
                sigma: names.spatial_sigma.unwrap_or(GAUSSIAN_MAP_SIGMA),
            },
            other => {
                return fail(
                    "spatial_kernel",
                    format!("spatial kernel `{other}` is not gaussian_truncated (e^(−d²/200) where above 0.1, the original script's) or exponential (e^(−d/20), §I.2's text)"),
                )
            }
        };
        let combine = |param, name: &str| match name {
            "average" => Ok(Combine::Average),
            "pooled" => Ok(Combine::Pooled),
            other => Err(MapOptionError {
                param,
                message: format!(
                    "`{other}` is not a way of combining start sets: average or pooled"
                ),
            }),
        };
        let direction = match names.direction_map {
            "smoothed" => DirectionMethod::Smoothed,
            "kernel" if names.direction_sigma.is_finite() && names.direction_sigma > 0.0 => {
                DirectionMethod::Kernel {
                    sigma: names.direction_sigma,
                }
            }
            "kernel" => {
                return fail(
                    "direction_sigma",
                    format!(
                        "direction kernel σ must be a positive number of radians, got {}",
                        names.direction_sigma
                    ),
                )
            }
            other => {
                return fail(
                    "direction_map",
                    format!(
                        "direction map `{other}` is not smoothed (§I.4, the default) or kernel"
                    ),
                )
            }
        };
        Ok(MapOptions {
            spatial,
            kernel,
            spatial_combine: combine("combine", names.combine)?,
            direction,
            direction_combine: combine("direction_combine", names.direction_combine)?,
        })
    }
}

/// The defaults of [`MapNames`].
impl Default for MapOptions {
    fn default() -> Self {
        MapOptions {
            spatial: SpatialNorm::Weighted,
            kernel: SpatialKernel::GaussianTruncated {
                sigma: GAUSSIAN_MAP_SIGMA,
            },
            spatial_combine: Combine::Average,
            direction: DirectionMethod::Smoothed,
            direction_combine: Combine::Pooled,
        }
    }
}

/// All sets' steps as one set.
pub fn pool(sets: &[Samples]) -> Samples {
    let mut out = Samples {
        units: vec![Vec::new(); sets.first().map_or(0, |s| s.units.len())],
        ..Samples::default()
    };
    for s in sets {
        out.x.extend(&s.x);
        out.y.extend(&s.y);
        out.heading.extend(&s.heading);
        for (a, b) in out.units.iter_mut().zip(&s.units) {
            a.extend(b);
        }
    }
    out
}

/// The mean over `per_set` of each unit's map.
fn averaged(per_set: &[Vec<Vec<f64>>], unit: usize, len: usize) -> Vec<f64> {
    let k = per_set.len() as f64;
    let mut out = vec![0.0; len];
    for maps in per_set {
        out.iter_mut()
            .zip(&maps[unit])
            .for_each(|(a, b)| *a += b / k);
    }
    out
}

/// Maps and scores of every unit from one or more sample sets (the rim and the random starts).
/// Spatial maps and direction maps are each combined over the sets as `options` says: made per
/// set and averaged, or made from all steps pooled. Skaggs information uses all sets' steps
/// together.
///
/// Every set must hold the same number of units, each with one activation per step.
pub fn score_units(sets: &[Samples], options: MapOptions) -> Vec<(UnitMaps, UnitScores)> {
    let units = sets.first().map_or(0, |s| s.units.len());
    let pooled = pool(sets);
    let parts = |combine: Combine| -> &[Samples] {
        match combine {
            Combine::Average => sets,
            Combine::Pooled => std::slice::from_ref(&pooled),
        }
    };
    let spatial_sets: Vec<Vec<Vec<f64>>> = parts(options.spatial_combine)
        .iter()
        .map(|s| {
            spatial_maps(s, options.spatial, options.kernel)
                .iter()
                .map(|m| mean_subtracted(m))
                .collect()
        })
        .collect();
    let direction_sets: Vec<Vec<Vec<f64>>> = parts(options.direction_combine)
        .iter()
        .map(|s| {
            s.units
                .iter()
                .map(|z| direction_map(z, &s.heading, options.direction))
                .collect()
        })
        .collect();
    (0..units)
        .map(|u| {
            let all_z = &pooled.units[u];
            if is_constant(all_z) {
                let maps = UnitMaps {
                    spatial: vec![0.0; CELLS],
                    direction: vec![0.0; ANGLES],
                };
                return (maps, UnitScores::default());
            }
            let spatial = averaged(&spatial_sets, u, CELLS);
            let direction = averaged(&direction_sets, u, ANGLES);
            let scores = UnitScores {
                spatial_score: spatial_score(&spatial),
                direction_score: direction_score(&direction),
                spatial_info: spatial_information(&pooled.x, &pooled.y, all_z),
                mvl: mvl(&direction),
            };
            (UnitMaps { spatial, direction }, scores)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXPONENTIAL: SpatialKernel = SpatialKernel::Exponential { sigma: MAP_SIGMA };

    #[test]
    fn the_default_options_are_the_default_names() {
        assert_eq!(
            MapOptions::parse(&MapNames::default()),
            Ok(MapOptions::default())
        );
    }

    /// Poses on a regular lattice covering the arena, every heading at each: uniform occupancy.
    fn lattice() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut x, mut y, mut h) = (vec![], vec![], vec![]);
        for ix in 0..15 {
            for iy in 0..15 {
                for k in 0..12 {
                    x.push(10.0 + 20.0 * ix as f64);
                    y.push(10.0 + 20.0 * iy as f64);
                    h.push(-PI + 2.0 * PI * (k as f64 + 0.5) / 12.0);
                }
            }
        }
        (x, y, h)
    }

    /// A deterministic stand-in for noise (xorshift, uniform in [−1, 1]).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    fn samples(units: Vec<Vec<f64>>) -> Samples {
        let (x, y, heading) = lattice();
        Samples {
            x,
            y,
            heading,
            units,
        }
    }

    #[test]
    fn grid_and_angles_match_the_spec() {
        assert_eq!(cell_point(0), (5.0, 5.0));
        assert_eq!(cell_point(29), (295.0, 5.0));
        assert_eq!(cell_point(30), (5.0, 15.0));
        assert_eq!(cell_point(CELLS - 1), (295.0, 295.0));
        assert_eq!(angle(0), -PI);
        assert!((angle(50)).abs() < 1e-15);
    }

    #[test]
    fn a_place_cell_scores_far_above_noise_and_a_head_direction_cell_far_above_noise() {
        let (x, y, h) = lattice();
        let place: Vec<f64> = x
            .iter()
            .zip(&y)
            .map(|(a, b)| {
                let d2 = (a - 80.0).powi(2) + (b - 220.0).powi(2);
                2.0 * (-d2 / (2.0 * 40.0f64.powi(2))).exp() - 1.0
            })
            .collect();
        let hd: Vec<f64> = h.iter().map(|t| (t - 1.0).cos().tanh()).collect();
        let mut units = vec![place, hd];
        units.extend((1..=4).map(|seed| noise(x.len(), seed)));
        for kernel in [
            EXPONENTIAL,
            SpatialKernel::GaussianTruncated {
                sigma: GAUSSIAN_MAP_SIGMA,
            },
        ] {
            let options = MapOptions {
                kernel,
                ..MapOptions::default()
            };
            let r = score_units(&[samples(units.clone())], options);
            let (place, hd) = (r[0].1, r[1].1);
            // Smoothed noise is a smooth random field, which §I.3's score rates at ≈0.3–0.5
            // (exponential kernel) or ≈0.2–0.3 (truncated Gaussian), and §I.5's at up to ≈0.6
            // (docs/representation.md): "far above" is a margin, not a ratio.
            for (_, n) in &r[2..] {
                assert!(
                    place.spatial_score > n.spatial_score + 0.15,
                    "{kernel}: {place:?} {n:?}"
                );
                assert!(
                    place.spatial_info > 10.0 * n.spatial_info,
                    "{place:?} {n:?}"
                );
                assert!(
                    hd.direction_score > n.direction_score + 0.15,
                    "{hd:?} {n:?}"
                );
                assert!(hd.mvl > 2.0 * n.mvl, "{hd:?} {n:?}");
            }
            // A place cell's map is one blob: most of the kernel mass stays in its sign class.
            assert!(place.spatial_score > 0.55, "{kernel}: {place:?}");
            // A head-direction cell carries no place information (uniform occupancy per heading).
            assert!(
                hd.spatial_score < 0.05 && hd.spatial_info < 0.01,
                "{kernel}: {hd:?}"
            );
        }
        let r = score_units(&[samples(units)], MapOptions::default());
        // Its tuning peaks where it was built to (1 rad), within half the lattice's 30° spacing.
        let dir = &r[1].0.direction;
        let peak = (0..ANGLES)
            .max_by(|&a, &b| dir[a].total_cmp(&dir[b]))
            .unwrap();
        assert!(
            (angle(peak) - 1.0).abs() < PI / 12.0 + 0.01,
            "{}",
            angle(peak)
        );
    }

    #[test]
    fn a_constant_unit_gets_zero_maps_and_zero_scores() {
        let n = lattice().0.len();
        let s = samples(vec![vec![0.7; n]]);
        let (maps, scores) = &score_units(&[s], MapOptions::default())[0];
        assert_eq!(*scores, UnitScores::default());
        assert!(maps.spatial.iter().all(|&v| v == 0.0));
        assert!(maps.direction.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn spatial_score_of_a_single_positive_cell_is_its_own_kernel_term() {
        // One cell at +a, the rest at −a/899: mean 0. S₊ = a², S₋ = Σ_{i,j≠c} K_ij (a/899)².
        let mut map = vec![-1.0 / 899.0; CELLS];
        map[0] = 1.0;
        let k = score_kernel();
        let mut minus = 0.0;
        for i in 1..CELLS {
            for j in 1..CELLS {
                let (ix, iy, jx, jy) = (i % GRID, i / GRID, j % GRID, j / GRID);
                minus += k[iy.abs_diff(jy) * GRID + ix.abs_diff(jx)] / 899.0 / 899.0;
            }
        }
        let energy = 1.0 + 899.0 / 899.0 / 899.0;
        let expected = (1.0 + minus) / energy / 100.0;
        assert!((spatial_score(&map) - expected).abs() < 1e-12);
        // Scale and offset do not matter.
        let scaled: Vec<f64> = map.iter().map(|v| 3.0 * v + 2.0).collect();
        assert!((spatial_score(&scaled) - expected).abs() < 1e-12);
    }

    #[test]
    fn spatial_map_weighted_average_of_one_point_is_its_activation() {
        let s = Samples {
            x: vec![100.0, 100.0],
            y: vec![50.0, 50.0],
            heading: vec![0.0, 1.0],
            units: vec![vec![0.25, 0.75]],
        };
        let w = spatial_maps(&s, SpatialNorm::Weighted, EXPONENTIAL);
        assert!(w[0].iter().all(|v| (v - 0.5).abs() < 1e-15));
        let l = spatial_maps(&s, SpatialNorm::Literal, EXPONENTIAL);
        // Literal: (1/N) Σ z g = 0.5 · g(cell, point); at the cell (95, 45) g = exp(−√50/20).
        let cell = 4 * GRID + 9;
        assert_eq!(cell_point(cell), (95.0, 45.0));
        let g = (-(50.0f64).sqrt() / 20.0).exp();
        assert!((l[0][cell] - 0.5 * g).abs() < 1e-15);
    }

    #[test]
    fn truncated_gaussian_map_keeps_only_near_samples_and_leaves_empty_points_at_zero() {
        let s = Samples {
            x: vec![100.0, 100.0],
            y: vec![50.0, 71.0],
            heading: vec![0.0, 1.0],
            units: vec![vec![0.25, 0.75]],
        };
        let kernel = SpatialKernel::GaussianTruncated { sigma: 10.0 };
        let w = &spatial_maps(&s, SpatialNorm::Weighted, kernel)[0];
        // (95, 45): the first sample at d² = 50 (g = e^(−0.25)); the second at d² = 701
        // (g = e^(−3.505) ≈ 0.03, below 0.1): left out, so the map is the first's activation.
        let near = 4 * GRID + 9;
        assert_eq!(cell_point(near), (95.0, 45.0));
        assert_eq!(w[near], 0.25);
        // (105, 65): d² = 250 and 61, both kept.
        let both = 6 * GRID + 10;
        assert_eq!(cell_point(both), (105.0, 65.0));
        let (g1, g2) = ((-250.0f64 / 200.0).exp(), (-61.0f64 / 200.0).exp());
        assert!((w[both] - (0.25 * g1 + 0.75 * g2) / (g1 + g2)).abs() < 1e-15);
        // No sample within reach: 0, whatever the norm.
        let far = CELLS - 1;
        assert_eq!(w[far], 0.0);
        let l = &spatial_maps(&s, SpatialNorm::Literal, kernel)[0];
        assert_eq!(l[far], 0.0);
        assert!((l[near] - 0.25 * (-0.25f64).exp() / 2.0).abs() < 1e-15);
        // The exponential kernel reaches every point.
        let e = &spatial_maps(&s, SpatialNorm::Weighted, EXPONENTIAL)[0];
        assert!(e[far] > 0.25 && e[far] < 0.75 && e[near] > 0.25);
    }

    #[test]
    fn spatial_score_does_not_see_a_mirrored_y_axis() {
        // The original script lays its maps out with rows at y = 295 − 10·row and scores them on an
        // unreversed grid. Mirroring keeps every grid distance, so the score is the same.
        let (x, y, h) = lattice();
        let place: Vec<f64> = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (-((a - 60.0).powi(2) + (b - 240.0).powi(2)) / 3000.0).exp())
            .collect();
        let units = vec![place, noise(x.len(), 9)];
        let s = Samples {
            x,
            y,
            heading: h,
            units,
        };
        let kernel = SpatialKernel::GaussianTruncated { sigma: 10.0 };
        for map in spatial_maps(&s, SpatialNorm::Weighted, kernel) {
            let mirrored: Vec<f64> = (0..CELLS)
                .map(|c| map[(GRID - 1 - c / GRID) * GRID + c % GRID])
                .collect();
            assert_ne!(mirrored, map);
            let (a, b) = (spatial_score(&map), spatial_score(&mirrored));
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }

    #[test]
    fn map_options_name_the_param_they_refuse() {
        let names = MapNames {
            spatial_kernel: "exponential",
            spatial_sigma: Some(5.0),
            ..MapNames::default()
        };
        assert_eq!(
            MapOptions::parse(&names).map(|o| o.kernel),
            Ok(SpatialKernel::Exponential { sigma: 5.0 })
        );
        let d = MapNames::default();
        for (names, param) in [
            (
                MapNames {
                    spatial_map: "flat",
                    ..d
                },
                "spatial_map",
            ),
            (
                MapNames {
                    spatial_kernel: "box",
                    ..d
                },
                "spatial_kernel",
            ),
            (
                MapNames {
                    spatial_sigma: Some(0.0),
                    ..d
                },
                "spatial_sigma",
            ),
            (
                MapNames {
                    spatial_sigma: Some(f64::NAN),
                    ..d
                },
                "spatial_sigma",
            ),
            (
                MapNames {
                    combine: "sum",
                    ..d
                },
                "combine",
            ),
            (
                MapNames {
                    direction_map: "sorted",
                    ..d
                },
                "direction_map",
            ),
            (
                MapNames {
                    direction_map: "kernel",
                    direction_sigma: -1.0,
                    ..d
                },
                "direction_sigma",
            ),
            (
                MapNames {
                    direction_combine: "sum",
                    ..d
                },
                "direction_combine",
            ),
        ] {
            let err = MapOptions::parse(&names).unwrap_err();
            assert_eq!(err.param, param, "{err}");
        }
    }

    #[test]
    fn direction_score_of_analytic_maps() {
        // A single positive spike and a single negative spike: both resultants are 1.
        let mut spike = vec![0.0; ANGLES];
        spike[10] = 1.0;
        spike[60] = -0.5;
        assert!((direction_score(&spike) - 1.0).abs() < 1e-12);
        // A cosine tuning: R⁺ = R⁻ = the mean resultant of a half-wave rectified cosine, π/4.
        let cosine: Vec<f64> = (0..ANGLES).map(|k| angle(k).cos()).collect();
        assert!((direction_score(&cosine) - PI / 4.0).abs() < 1e-3);
        // MVL of 1 + cos(φ) (von Mises-like with min 0): |Σ(1+cos)e^{iφ}|/Σ(1+cos) = 1/2.
        assert!((mvl(&cosine) - 0.5).abs() < 1e-12);
        assert_eq!(direction_score(&[0.0; ANGLES]), 0.0);
        assert_eq!(mvl(&[0.3; ANGLES]), 0.0);
    }

    #[test]
    fn gaussian_filter_matches_scipy() {
        // scipy 1.17 `gaussian_filter1d(np.arange(8.0) ** 2, 3)`: the kernel (radius 12) is
        // longer than the input, so the reflection repeats.
        let v: Vec<f64> = (0..8).map(|i| (i * i) as f64).collect();
        let f = gaussian_filter1d(&v, 3.0);
        let scipy = [
            6.81085897,
            8.28484031,
            11.09559081,
            14.94172105,
            19.33193181,
            23.60347546,
            27.016014,
            28.91556758,
        ];
        for (a, b) in f.iter().zip(scipy) {
            assert!((a - b).abs() < 1e-7, "{f:?}");
        }
        assert!(gaussian_filter1d(&[2.0; 5], 3.0)
            .iter()
            .all(|v| (v - 2.0).abs() < 1e-12));
    }

    #[test]
    fn the_middle_copy_shortcut_equals_filtering_the_tiled_sequence() {
        for n in [3, 12, 13, 40] {
            let v: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
            let tiled: Vec<f64> = v.iter().chain(&v).chain(&v).copied().collect();
            let full = gaussian_filter1d(&tiled, SMOOTH_SIGMA);
            for (a, b) in smooth_middle_copy(&v).iter().zip(&full[n..2 * n]) {
                assert!((a - b).abs() < 1e-12, "n = {n}");
            }
        }
    }

    #[test]
    fn interp_matches_numpy_at_ends_repeats_and_inside() {
        let xp = [0.0, 1.0, 1.0, 2.0];
        let fp = [0.0, 10.0, 20.0, 40.0];
        assert_eq!(interp(-1.0, &xp, &fp), 0.0);
        assert_eq!(interp(0.5, &xp, &fp), 5.0);
        // At a repeated abscissa numpy takes the last of the repeats.
        assert_eq!(interp(1.0, &xp, &fp), 20.0);
        assert_eq!(interp(1.5, &xp, &fp), 30.0);
        assert_eq!(interp(2.0, &xp, &fp), 40.0);
        assert_eq!(interp(9.0, &xp, &fp), 40.0);
    }

    #[test]
    fn skaggs_information_of_a_unit_active_in_one_of_k_equal_bins_is_log2_k() {
        // Four occupied bins, equal occupancy, activity (after the shift) only in one: log2(4).
        let x = vec![5.0, 15.0, 25.0, 35.0];
        let y = vec![5.0; 4];
        let z = vec![-1.0, -1.0, 1.0, -1.0];
        assert!((spatial_information(&x, &y, &z) - 2.0).abs() < 1e-12);
        assert_eq!(spatial_information(&x, &y, &[0.5; 4]), 0.0);
    }

    #[test]
    fn averaged_sets_equal_the_mean_of_each_sets_maps() {
        let (x, y, h) = lattice();
        let n = x.len();
        let a = Samples {
            x: x.clone(),
            y: y.clone(),
            heading: h.clone(),
            units: vec![noise(n, 5)],
        };
        let b = Samples {
            x: x.iter().map(|v| 300.0 - v).collect(),
            y,
            heading: h,
            units: vec![noise(n, 6)],
        };
        let sets = [a.clone(), b.clone()];
        let one = pool(&sets);
        assert_eq!(one.len(), a.len() + b.len());
        for options in [
            MapOptions::default(),
            MapOptions {
                kernel: EXPONENTIAL,
                spatial_combine: Combine::Pooled,
                direction_combine: Combine::Average,
                ..MapOptions::default()
            },
        ] {
            let both = &score_units(&sets, options)[0].0;
            let ra = &score_units(std::slice::from_ref(&a), options)[0].0;
            let rb = &score_units(std::slice::from_ref(&b), options)[0].0;
            let rp = &score_units(std::slice::from_ref(&one), options)[0].0;
            let (spatial, direction): (Vec<f64>, Vec<f64>) = match options.spatial_combine {
                Combine::Average => (
                    ra.spatial
                        .iter()
                        .zip(&rb.spatial)
                        .map(|(p, q)| (p + q) / 2.0)
                        .collect(),
                    rp.direction.clone(),
                ),
                Combine::Pooled => (
                    rp.spatial.clone(),
                    ra.direction
                        .iter()
                        .zip(&rb.direction)
                        .map(|(p, q)| (p + q) / 2.0)
                        .collect(),
                ),
            };
            for (got, want) in both.spatial.iter().zip(&spatial) {
                assert!((got - want).abs() < 1e-12, "{options:?}");
            }
            for (got, want) in both.direction.iter().zip(&direction) {
                assert!((got - want).abs() < 1e-12, "{options:?}");
            }
            // The two ways differ on these sets (they are not a trivial case).
            let pooled_spatial_diff = rp
                .spatial
                .iter()
                .zip(&ra.spatial)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(pooled_spatial_diff > 1e-3);
        }
    }

    #[test]
    fn an_empty_point_of_one_set_counts_as_activation_zero_in_the_average() {
        // The original averages the two sets' raw heatmaps (0 where a set has no sample) and the
        // score subtracts the mean afterwards; averaging mean-subtracted maps is the same (linear).
        let left = Samples {
            x: vec![20.0, 20.0],
            y: vec![150.0, 160.0],
            heading: vec![0.0, 0.5],
            units: vec![vec![0.6, 0.8]],
        };
        let right = Samples {
            x: vec![280.0, 280.0],
            y: vec![150.0, 160.0],
            heading: vec![0.0, 0.5],
            units: vec![vec![-0.2, 0.4]],
        };
        let kernel = SpatialKernel::GaussianTruncated { sigma: 10.0 };
        let raw: Vec<Vec<f64>> = [&left, &right]
            .iter()
            .map(|s| spatial_maps(s, SpatialNorm::Weighted, kernel).remove(0))
            .collect();
        let average: Vec<f64> = raw[0]
            .iter()
            .zip(&raw[1])
            .map(|(p, q)| (p + q) / 2.0)
            .collect();
        let want = mean_subtracted(&average);
        let got = &score_units(&[left, right], MapOptions::default())[0]
            .0
            .spatial;
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-15);
        }
        // A cell near the left samples holds half their weighted mean (the right set adds 0 there).
        let cell = 15 * GRID + 1;
        assert_eq!(cell_point(cell), (15.0, 155.0));
        assert!((average[cell] - raw[0][cell] / 2.0).abs() < 1e-15 && raw[0][cell] > 0.6);
    }

    #[test]
    fn resultants_point_where_the_values_concentrate() {
        // +1 at φ = 0 (k = 50 of 100), −1 at φ = π/2 (k = 75).
        let mut v = vec![0.0; ANGLES];
        v[50] = 1.0;
        v[75] = -1.0;
        let (len, a) = resultant_arrow(&v, true);
        assert!((len - 1.0).abs() < 1e-9 && a.abs() < 1e-9);
        let (len, a) = resultant_arrow(&v, false);
        assert!((len - 1.0).abs() < 1e-9 && (a - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(resultant_arrow(&[0.0; ANGLES], true), (0.0, 0.0));
        // A missing cell is skipped.
        v[10] = f64::NAN;
        assert!((resultant_arrow(&v, true).0 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_arrows_lengths_are_the_direction_scores_r_plus_and_r_minus() {
        let map: Vec<f64> = (0..ANGLES)
            .map(|k| (angle(k) - 0.7).cos() + 0.3 * (3.0 * angle(k)).sin())
            .collect();
        let (plus, a) = resultant_arrow(&map, true);
        let (minus, b) = resultant_arrow(&map, false);
        assert!(((plus + minus) / 2.0 - direction_score(&map)).abs() < 1e-12);
        // The cosine's peak is at 0.7 rad and its trough opposite.
        assert!((a - 0.7).abs() < 0.3 && (b - (0.7 - std::f64::consts::PI)).abs() < 0.3);
    }
}
