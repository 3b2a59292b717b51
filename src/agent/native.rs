//! The native backend: forward, backward through time and the PPO/aux losses of the GRU actor-critic,
//! written out in plain Rust over f32 buffers.
//!
//! The forward pass runs on a transposed copy of the weights (`axpy`s over outputs), layer by layer
//! over a time step's samples; the backward pass through time on the stored `(out, in)` layout
//! (`axpy`s over inputs) carries only the input gradients and stores each layer's output gradient,
//! and the weight gradients follow as one pass per layer over the minibatch, each element's
//! products added in the order the samples were visited (what adding them inside the loop did).
//!
//! Why hand-written: at width 16 a PyTorch/tch op costs more in dispatch than in arithmetic, so the same
//! update through libtorch is ≈5–6× slower (TORCH_SETUP.md). The kernels are dot products with eight
//! independent accumulators and `axpy`s; on CPUs with AVX2, `act` and `loss_and_grad` run the matrix
//! kernels as hand-written AVX2 ([`Kernels`]) that keep a layer's outputs in registers. The summation
//! order of every element is fixed and no multiply-add is fused, so results are bit-identical on every
//! CPU (`avx2_kernels_are_bit_identical_to_scalar`).

use super::expf;
use super::loss::{CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch};
use super::model::{HeadKind, ModelSpec, ParamLayout};

/// Offsets of every tensor in the flat parameter vector.
#[derive(Debug, Clone)]
struct Offsets {
    w_ih: usize,
    w_hh: usize,
    b_ih: usize,
    b_hh: usize,
    actor: [(usize, usize); 2],
    critic: [(usize, usize); 2],
    value: (usize, usize),
    aux: Vec<(usize, usize, usize, HeadKind)>,
    policy: (usize, usize),
}

impl Offsets {
    fn new(spec: &ModelSpec, layout: &ParamLayout) -> Offsets {
        let at = |name: &str| {
            layout
                .get(name)
                .map(|e| e.offset)
                .unwrap_or_else(|| unreachable!("{name} is in every layout"))
        };
        let aux = spec
            .aux_heads
            .iter()
            .enumerate()
            .map(|(k, h)| {
                let w = at(&format!("aux{k}.{}.weight", h.task.name()));
                let b = at(&format!("aux{k}.{}.bias", h.task.name()));
                (w, b, h.outputs(), h.kind)
            })
            .collect();
        Offsets {
            w_ih: at("gru.weight_ih"),
            w_hh: at("gru.weight_hh"),
            b_ih: at("gru.bias_ih"),
            b_hh: at("gru.bias_hh"),
            actor: [
                (at("actor0.weight"), at("actor0.bias")),
                (at("actor1.weight"), at("actor1.bias")),
            ],
            critic: [
                (at("critic0.weight"), at("critic0.bias")),
                (at("critic1.weight"), at("critic1.bias")),
            ],
            value: (at("critic_head.weight"), at("critic_head.bias")),
            aux,
            policy: (at("policy.weight"), at("policy.bias")),
        }
    }
}

/// Dot product with eight independent partial sums (vectorisable, fixed order).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; 8];
    let chunks = n / 8;
    for c in 0..chunks {
        let (x, y) = (&a[c * 8..c * 8 + 8], &b[c * 8..c * 8 + 8]);
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    for k in chunks * 8..n {
        acc[k - chunks * 8] += a[k] * b[k];
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// `y += alpha · x`.
#[inline(always)]
fn axpy(y: &mut [f32], alpha: f32, x: &[f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `out = W x + b` from `Wᵀ` stored row-major `(x.len(), out.len())`: a sum of `axpy`s, which
/// vectorises over the outputs without horizontal reductions (≈2× fewer instructions than dots).
#[inline(always)]
fn affine_t(wt: &[f32], b: &[f32], x: &[f32], out: &mut [f32]) {
    let m = out.len();
    out.copy_from_slice(b);
    for (i, &xi) in x.iter().enumerate() {
        axpy(out, xi, &wt[i * m..(i + 1) * m]);
    }
}

/// One vector per sample, each `len` long, sample `s`'s at `data[s · stride + offset..]`: how the
/// backward pass hands a layer's stored inputs and output gradients to [`weight_grad`].
#[derive(Debug, Clone, Copy)]
struct Rows<'a> {
    data: &'a [f32],
    stride: usize,
    offset: usize,
    len: usize,
}

impl<'a> Rows<'a> {
    /// Whole rows of `len` values.
    fn dense(data: &'a [f32], len: usize) -> Rows<'a> {
        Rows {
            data,
            stride: len,
            offset: 0,
            len,
        }
    }

    #[inline(always)]
    fn row(&self, s: usize) -> &'a [f32] {
        let start = s * self.stride + self.offset;
        &self.data[start..start + self.len]
    }
}

/// The input gradient of `y = W x + b`: `dx += Wᵀ dy`, row `o` of `W` added for `o = 0, 1, …`,
/// skipping zeros of `dy`.
#[inline(always)]
fn backward_dx(w: &[f32], dy: &[f32], dx: &mut [f32]) {
    let n = dx.len();
    for (o, &g) in dy.iter().enumerate() {
        if g != 0.0 {
            axpy(dx, g, &w[o * n..(o + 1) * n]);
        }
    }
}

/// The weight gradient of `y = W x + b` over a minibatch: `dW += dy_s x_sᵀ` (skipped where
/// `dy_s[o]` is zero) and `db += dy_s` for the samples `s` of `order`, in that order. Each element
/// receives its products in sample order, so deferring these sums to after the backward pass
/// through time changes no bit.
#[inline(always)]
fn weight_grad(dy: Rows, x: Rows, order: &[usize], dw: &mut [f32], db: &mut [f32]) {
    let n = x.len;
    for &s in order {
        let (g, xs) = (dy.row(s), x.row(s));
        for (o, &go) in g.iter().enumerate() {
            if go != 0.0 {
                axpy(&mut dw[o * n..(o + 1) * n], go, xs);
            }
            db[o] += go;
        }
    }
}

/// The GRU gates of one sample from its pre-activations `gi = W_ih x + b_ih`, `gh = W_hh h + b_hh`
/// (`3w` each, gate order r, z, n) and the previous state `hp`, for elements `start..w`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gru_gates(
    start: usize,
    gi: &[f32],
    gh: &[f32],
    hp: &[f32],
    r: &mut [f32],
    z: &mut [f32],
    n: &mut [f32],
    gh_n: &mut [f32],
    h: &mut [f32],
) {
    let w = hp.len();
    // Every slice exactly `w` long, so the loop runs without bounds checks.
    let (gi_r, gi_z, gi_n) = (&gi[..w], &gi[w..2 * w], &gi[2 * w..3 * w]);
    let (gh_r, gh_z, gh_nn) = (&gh[..w], &gh[w..2 * w], &gh[2 * w..3 * w]);
    let (r, z, n, gh_n, h) = (
        &mut r[..w],
        &mut z[..w],
        &mut n[..w],
        &mut gh_n[..w],
        &mut h[..w],
    );
    for j in start..w {
        r[j] = sigmoid(gi_r[j] + gh_r[j]);
        z[j] = sigmoid(gi_z[j] + gh_z[j]);
        gh_n[j] = gh_nn[j];
        n[j] = tanh(gi_n[j] + r[j] * gh_n[j]);
        h[j] = (1.0 - z[j]) * n[j] + z[j] * hp[j];
    }
}

/// [`gru_gates`] for elements `start..w` of every sample of one time step: rows of `3w` in `gi`
/// and `gh`, of `w` in the rest.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gru_gates_rows(
    start: usize,
    w: usize,
    gi: &[f32],
    gh: &[f32],
    hp: &[f32],
    r: &mut [f32],
    z: &mut [f32],
    n: &mut [f32],
    gh_n: &mut [f32],
    h: &mut [f32],
) {
    for s in 0..hp.len() / w {
        let (g3, g1) = (s * 3 * w..(s + 1) * 3 * w, s * w..(s + 1) * w);
        gru_gates(
            start,
            &gi[g3.clone()],
            &gh[g3],
            &hp[g1.clone()],
            &mut r[g1.clone()],
            &mut z[g1.clone()],
            &mut n[g1.clone()],
            &mut gh_n[g1.clone()],
            &mut h[g1],
        );
    }
}

/// The stored activations of one sample's GRU step that its backward pass reads.
#[derive(Debug, Clone, Copy)]
struct GruStep<'a> {
    r: &'a [f32],
    z: &'a [f32],
    n: &'a [f32],
    gh_n: &'a [f32],
    h_prev: &'a [f32],
}

/// Backward of [`gru_gates`] for elements `start..w`: from `dh` (the gradient of the new state)
/// the gradients of the pre-activations `dgi`, `dgh` (`3w` each) and of the previous state, `dhp`.
#[inline(always)]
fn gru_gates_backward(
    start: usize,
    st: GruStep,
    dh: &[f32],
    dhp: &mut [f32],
    dgi: &mut [f32],
    dgh: &mut [f32],
) {
    let w = dh.len();
    let (r, z, n, ghn, hp) = (
        &st.r[..w],
        &st.z[..w],
        &st.n[..w],
        &st.gh_n[..w],
        &st.h_prev[..w],
    );
    let dhp = &mut dhp[..w];
    let (dgi_r, rest) = dgi[..3 * w].split_at_mut(w);
    let (dgi_z, dgi_n) = rest.split_at_mut(w);
    let (dgh_r, rest) = dgh[..3 * w].split_at_mut(w);
    let (dgh_z, dgh_n) = rest.split_at_mut(w);
    for k in start..w {
        let g = dh[k];
        let dn = g * (1.0 - z[k]);
        let dz = g * (hp[k] - n[k]);
        dhp[k] = g * z[k];
        let dn_pre = dn * (1.0 - n[k] * n[k]);
        let dr = dn_pre * ghn[k];
        let dr_pre = dr * r[k] * (1.0 - r[k]);
        let dz_pre = dz * z[k] * (1.0 - z[k]);
        dgi_r[k] = dr_pre;
        dgi_z[k] = dz_pre;
        dgi_n[k] = dn_pre;
        dgh_r[k] = dr_pre;
        dgh_z[k] = dz_pre;
        dgh_n[k] = dn_pre * r[k];
    }
}

/// The matrix kernels both passes are written over. [`Scalar`] is the reference; [`avx2::Avx2`]
/// performs the same multiplications and additions in the same order for every output element, eight
/// elements to a register, so the two give bit-identical results (no FMA, no reassociation).
trait Kernels: Copy {
    /// [`affine_t`] of several samples: rows of `x` (each `wt.len() / b.len()` long) into rows of
    /// `out` (each `b.len()` long).
    fn affine_rows(self, wt: &[f32], b: &[f32], x: &[f32], out: &mut [f32]);
    /// [`backward_dx`] of several samples: row `k` of `dy` (each `w.len() / dy.len` long) into
    /// row `k` of `dx`.
    fn backward_dx(self, w: &[f32], dy: Rows, dx: &mut [f32]);
    /// See [`weight_grad`].
    fn weight_grad(self, dy: Rows, x: Rows, order: &[usize], dw: &mut [f32], db: &mut [f32]);
    /// [`tanh`] of every element, in place.
    fn tanh_all(self, v: &mut [f32]);
    /// [`expf::exp`] of every element, in place.
    fn exp_all(self, v: &mut [f32]);
    /// [`gru_gates`] (all elements) of every sample of one time step: rows of `3w` in `gi` and
    /// `gh`, of `w` in the rest.
    #[allow(clippy::too_many_arguments)]
    fn gru_gates(
        self,
        w: usize,
        gi: &[f32],
        gh: &[f32],
        hp: &[f32],
        r: &mut [f32],
        z: &mut [f32],
        n: &mut [f32],
        gh_n: &mut [f32],
        h: &mut [f32],
    );
    /// See [`gru_gates_backward`] (all elements).
    fn gru_gates_backward(
        self,
        st: GruStep,
        dh: &[f32],
        dhp: &mut [f32],
        dgi: &mut [f32],
        dgh: &mut [f32],
    );
}

/// The portable kernels: the reference the vectorised ones are tested against, and the fallback.
#[derive(Debug, Clone, Copy)]
struct Scalar;

impl Kernels for Scalar {
    #[inline(always)]
    fn affine_rows(self, wt: &[f32], b: &[f32], x: &[f32], out: &mut [f32]) {
        let (m, n) = (b.len(), wt.len() / b.len());
        for (xs, o) in x.chunks_exact(n).zip(out.chunks_exact_mut(m)) {
            affine_t(wt, b, xs, o);
        }
    }

    #[inline(always)]
    fn backward_dx(self, w: &[f32], dy: Rows, dx: &mut [f32]) {
        let n = w.len() / dy.len;
        for (k, d) in dx.chunks_exact_mut(n).enumerate() {
            backward_dx(w, dy.row(k), d);
        }
    }

    #[inline(always)]
    fn weight_grad(self, dy: Rows, x: Rows, order: &[usize], dw: &mut [f32], db: &mut [f32]) {
        weight_grad(dy, x, order, dw, db);
    }

    #[inline(always)]
    fn tanh_all(self, v: &mut [f32]) {
        for x in v.iter_mut() {
            *x = tanh(*x);
        }
    }

    #[inline(always)]
    fn exp_all(self, v: &mut [f32]) {
        for x in v.iter_mut() {
            *x = expf::exp(*x);
        }
    }

    #[inline(always)]
    fn gru_gates(
        self,
        w: usize,
        gi: &[f32],
        gh: &[f32],
        hp: &[f32],
        r: &mut [f32],
        z: &mut [f32],
        n: &mut [f32],
        gh_n: &mut [f32],
        h: &mut [f32],
    ) {
        gru_gates_rows(0, w, gi, gh, hp, r, z, n, gh_n, h);
    }

    #[inline(always)]
    fn gru_gates_backward(
        self,
        st: GruStep,
        dh: &[f32],
        dhp: &mut [f32],
        dgi: &mut [f32],
        dgh: &mut [f32],
    ) {
        gru_gates_backward(0, st, dh, dhp, dgi, dgh);
    }
}

/// AVX2 versions of the kernels. At width 16 the compiler's own vectorisation of [`axpy`] loses to
/// the scalar build (the loops are too short for its unrolled bodies, and every `axpy` reloads and
/// stores its output); these keep up to six registers of outputs live across a whole layer.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::expf::{self, C0, C1, C2, INV_LN2_N, SHIFT, SPECIAL_TOP, TABLE};
    use super::{GruStep, Kernels, Rows};
    use std::arch::x86_64::{
        __m128, __m256, _mm256_add_epi64, _mm256_add_pd, _mm256_add_ps, _mm256_and_si256,
        _mm256_andnot_ps, _mm256_blendv_ps, _mm256_castpd_si256, _mm256_castps256_ps128,
        _mm256_castsi256_pd, _mm256_cmp_ps, _mm256_cmpgt_epi32, _mm256_cvtpd_ps, _mm256_cvtps_pd,
        _mm256_div_ps, _mm256_extractf128_ps, _mm256_i64gather_epi64, _mm256_loadu_ps,
        _mm256_maskload_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_pd, _mm256_mul_ps,
        _mm256_set1_epi32, _mm256_set1_epi64x, _mm256_set1_pd, _mm256_set1_ps, _mm256_setr_epi32,
        _mm256_setzero_ps, _mm256_slli_epi64, _mm256_storeu_ps, _mm256_sub_pd, _mm256_sub_ps,
        _mm_and_si128, _mm_castps_si128, _mm_cmpgt_epi32, _mm_loadu_ps, _mm_movehl_ps,
        _mm_movemask_epi8, _mm_set1_epi32, _mm_srli_epi32, _mm_store_ss, _mm_storel_epi64,
        _mm_storeu_ps, _CMP_LT_OQ, _CMP_NEQ_UQ,
    };

    /// Most output registers a kernel holds at once (plus a broadcast and a load: 8 of 16 ymm).
    const MAX_REGS: usize = 6;

    /// The samples [`affine_rows`] and [`backward_dx`] take to a register block (of two registers
    /// of outputs each: 12 accumulators). A block reads its slice of the weights once for all of
    /// them: at width 64 the GRU's 48 KB `W_hh` does not fit in L1 and a minibatch has 6 samples
    /// to a time step, so blocks of 2 samples read it from L2 three times a step.
    const GROUP: usize = 6;

    /// The `x` and `dy` rows [`weight_grad`] works through at a time: at width 64 a column block's
    /// share of them is at most ≈24 KiB, within a 32 KiB L1, and `dW` (48 KB for `W_hh`) goes
    /// through L2 once every 64 samples or more.
    const CHUNK_BYTES: usize = 64 * 1024;

    /// Proof that the running CPU has AVX2: only [`Avx2::detect`] makes one.
    #[derive(Debug, Clone, Copy)]
    pub(super) struct Avx2(());

    impl Avx2 {
        pub(super) fn detect() -> Option<Avx2> {
            std::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
    }

    impl Kernels for Avx2 {
        #[inline(always)]
        fn affine_rows(self, wt: &[f32], b: &[f32], x: &[f32], out: &mut [f32]) {
            // SAFETY: an `Avx2` exists only on a CPU with AVX2.
            unsafe { affine_rows(wt, b, x, out) }
        }

        #[inline(always)]
        fn backward_dx(self, w: &[f32], dy: Rows, dx: &mut [f32]) {
            // SAFETY: as above.
            unsafe { backward_dx(w, dy, dx) }
        }

        #[inline(always)]
        fn weight_grad(self, dy: Rows, x: Rows, order: &[usize], dw: &mut [f32], db: &mut [f32]) {
            // SAFETY: as above.
            unsafe { weight_grad(dy, x, order, dw, db) }
        }

        #[inline(always)]
        fn tanh_all(self, v: &mut [f32]) {
            // SAFETY: as above.
            unsafe { tanh_all(v) }
        }

        #[inline(always)]
        fn exp_all(self, v: &mut [f32]) {
            // SAFETY: as above.
            unsafe { exp_all(v) }
        }

        #[inline(always)]
        fn gru_gates(
            self,
            w: usize,
            gi: &[f32],
            gh: &[f32],
            hp: &[f32],
            r: &mut [f32],
            z: &mut [f32],
            n: &mut [f32],
            gh_n: &mut [f32],
            h: &mut [f32],
        ) {
            // SAFETY: as above.
            unsafe { gru_gates(w, gi, gh, hp, r, z, n, gh_n, h) }
        }

        #[inline(always)]
        fn gru_gates_backward(
            self,
            st: GruStep,
            dh: &[f32],
            dhp: &mut [f32],
            dgi: &mut [f32],
            dgh: &mut [f32],
        ) {
            // SAFETY: as above.
            unsafe { gru_gates_backward(st, dh, dhp, dgi, dgh) }
        }
    }

    /// How many registers the next block of `left` elements takes (0: fewer than 8 left).
    #[inline(always)]
    fn regs(left: usize) -> usize {
        (left / 8).min(MAX_REGS)
    }

    /// Whether rows `ks` of `dy` hold no zero (a NaN is no zero, as for the scalar code's
    /// `!= 0.0`): then the kernels that skip zeros may add every product plainly. Without
    /// short-circuits, so that it vectorises.
    #[inline(always)]
    fn no_zeros(dy: Rows, ks: impl Iterator<Item = usize>) -> bool {
        ks.fold(true, |ok, k| {
            dy.row(k).iter().fold(ok, |ok, &g| ok & (g != 0.0))
        })
    }

    /// [`super::affine_t`] of every row of `x`: outputs `o..o + 8R` of `G` samples at a time start
    /// from the bias and add `x_i · Wᵀ[i]` for `i = 0, 1, …` in registers (several samples, so
    /// that a narrow layer's additions are not one dependency chain); the last `m mod 8` outputs
    /// likewise in masked registers ([`tail_block`]).
    #[target_feature(enable = "avx2")]
    unsafe fn affine_rows(wt: &[f32], b: &[f32], x: &[f32], out: &mut [f32]) {
        let m = b.len();
        let n = wt.len() / m;
        let samples = out.len() / m;
        let (wt, x, out) = (&wt[..n * m], &x[..samples * n], &mut out[..samples * m]);
        let mut o = 0;
        while regs(m - o) > 0 {
            o += 8 * match regs(m - o) {
                1 => rows_blocks::<1>(wt, b, x, out, o),
                _ => rows_blocks::<2>(wt, b, x, out, o),
            };
        }
        if o < m {
            let mut k = 0;
            while k + 4 <= samples {
                tail_block::<4>(wt, b, x, out, o, k);
                k += 4;
            }
            for k in k..samples {
                tail_block::<1>(wt, b, x, out, o, k);
            }
        }
    }

    /// The last `m − o < 8` outputs of samples `k..k + G` of [`affine_rows`], in one register per
    /// sample whose lanes past the outputs are neither loaded nor stored (the policy head's 4
    /// logits, the aux heads).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn tail_block<const G: usize>(
        wt: &[f32],
        b: &[f32],
        x: &[f32],
        out: &mut [f32],
        o: usize,
        k: usize,
    ) {
        let m = b.len();
        let n = wt.len() / m;
        let lanes = _mm256_cmpgt_epi32(
            _mm256_set1_epi32((m - o) as i32),
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
        );
        let bias = _mm256_maskload_ps(b[o..].as_ptr(), lanes);
        let mut acc = [bias; G];
        let xs = &x[k * n..(k + G) * n];
        for i in 0..n {
            let wv = _mm256_maskload_ps(wt[i * m + o..(i + 1) * m].as_ptr(), lanes);
            for (g, a) in acc.iter_mut().enumerate() {
                *a = _mm256_add_ps(*a, _mm256_mul_ps(_mm256_set1_ps(xs[g * n + i]), wv));
            }
        }
        for (g, a) in acc.iter().enumerate() {
            store_first(&mut out[(k + g) * m + o..(k + g + 1) * m], *a);
        }
    }

    /// The first `dst.len() < 8` lanes of `v` into `dst`, four, two and one at a time: AMD CPUs
    /// run a masked store as microcode (≈ 4 % of `affine_rows`'s time at width 16).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn store_first(dst: &mut [f32], v: __m256) {
        assert!(dst.len() < 8);
        let (mut at, mut part) = (0, _mm256_castps256_ps128(v));
        if dst.len() >= 4 {
            _mm_storeu_ps(dst.as_mut_ptr(), part);
            (at, part) = (4, _mm256_extractf128_ps::<1>(v));
        }
        // SAFETY (both): `at + 2 ≤ len`, `at + 1 ≤ len` by the tests.
        if dst.len() - at >= 2 {
            _mm_storel_epi64(dst.as_mut_ptr().add(at).cast(), _mm_castps_si128(part));
            (at, part) = (at + 2, _mm_movehl_ps(part, part));
        }
        if dst.len() > at {
            _mm_store_ss(dst.as_mut_ptr().add(at), part);
        }
    }

    /// Outputs `o..o + 8R` of every sample of [`affine_rows`], [`GROUP`] samples to a block and
    /// the remainder in one smaller block; returns `R`. The caller checked `o + 8R ≤ b.len()` and
    /// the lengths.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn rows_blocks<const R: usize>(
        wt: &[f32],
        b: &[f32],
        x: &[f32],
        out: &mut [f32],
        o: usize,
    ) -> usize {
        let samples = out.len() / b.len();
        let mut k = 0;
        while k + GROUP <= samples {
            rows_block::<GROUP, R>(wt, b, x, out, o, k);
            k += GROUP;
        }
        match samples - k {
            0 => {}
            1 => rows_block::<1, R>(wt, b, x, out, o, k),
            2 => rows_block::<2, R>(wt, b, x, out, o, k),
            3 => rows_block::<3, R>(wt, b, x, out, o, k),
            4 => rows_block::<4, R>(wt, b, x, out, o, k),
            _ => rows_block::<5, R>(wt, b, x, out, o, k),
        }
        R
    }

    /// Outputs `o..o + 8R` of samples `k..k + G` of [`affine_rows`].
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn rows_block<const G: usize, const R: usize>(
        wt: &[f32],
        b: &[f32],
        x: &[f32],
        out: &mut [f32],
        o: usize,
        k: usize,
    ) {
        let m = b.len();
        let n = wt.len() / m;
        let bias = &b[o..o + 8 * R];
        let mut acc = [[_mm256_setzero_ps(); R]; G];
        for a in acc.iter_mut() {
            for (r, v) in a.iter_mut().enumerate() {
                *v = _mm256_loadu_ps(bias[8 * r..].as_ptr());
            }
        }
        // Through pointers: slices here put bounds checks in the inner loop.
        assert!((k + G) * n <= x.len() && n * m <= wt.len() && o + 8 * R <= m);
        let xs = x.as_ptr().add(k * n);
        for i in 0..n {
            // SAFETY: `i < n`, `g < G` and `8r + 8 ≤ 8R` keep both within the assert's bounds.
            let row = wt.as_ptr().add(i * m + o);
            for (g, a) in acc.iter_mut().enumerate() {
                let xv = _mm256_set1_ps(*xs.add(g * n + i));
                for (r, v) in a.iter_mut().enumerate() {
                    *v = _mm256_add_ps(*v, _mm256_mul_ps(xv, _mm256_loadu_ps(row.add(8 * r))));
                }
            }
        }
        for (g, a) in acc.iter().enumerate() {
            let dst = &mut out[(k + g) * m + o..(k + g) * m + o + 8 * R];
            for (r, v) in a.iter().enumerate() {
                _mm256_storeu_ps(dst[8 * r..].as_mut_ptr(), *v);
            }
        }
    }

    /// [`super::backward_dx`] of every row of `dy`: each `dx` element receives `dy_o · W[o]` in
    /// order `o = 0, 1, …` (skipping zeros), with blocks of `dx` of `G` samples held in registers
    /// across `o`, so that a narrow layer's additions are not one dependency chain and each row of
    /// `W` is loaded once for the `G` samples; columns past the last multiple of 8 one element at a
    /// time, again in order `o`.
    #[target_feature(enable = "avx2")]
    unsafe fn backward_dx(w: &[f32], dy: Rows, dx: &mut [f32]) {
        let n = w.len() / dy.len;
        let samples = dx.len() / n;
        let (w, dx) = (&w[..dy.len * n], &mut dx[..samples * n]);
        let clean = no_zeros(dy, 0..samples);
        let mut j = 0;
        while regs(n - j) > 0 {
            j += 8 * match regs(n - j) {
                1 => dx_blocks::<1>(w, dy, dx, j, clean),
                _ => dx_blocks::<2>(w, dy, dx, j, clean),
            };
        }
        for (k, d) in dx.chunks_exact_mut(n).enumerate() {
            let g = dy.row(k);
            for c in j..n {
                for (o, &go) in g.iter().enumerate() {
                    if go != 0.0 {
                        d[c] += go * w[o * n + c];
                    }
                }
            }
        }
    }

    /// Columns `j..j + 8R` of every sample of [`backward_dx`], [`GROUP`] samples to a block and
    /// the remainder in one smaller block; returns `R`. The caller checked `j + 8R ≤ n` and the
    /// lengths.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn dx_blocks<const R: usize>(
        w: &[f32],
        dy: Rows,
        dx: &mut [f32],
        j: usize,
        clean: bool,
    ) -> usize {
        let samples = dx.len() / (w.len() / dy.len);
        let mut k = 0;
        while k + GROUP <= samples {
            dx_block::<GROUP, R>(w, dy, dx, j, k, clean);
            k += GROUP;
        }
        match samples - k {
            0 => {}
            1 => dx_block::<1, R>(w, dy, dx, j, k, clean),
            2 => dx_block::<2, R>(w, dy, dx, j, k, clean),
            3 => dx_block::<3, R>(w, dy, dx, j, k, clean),
            4 => dx_block::<4, R>(w, dy, dx, j, k, clean),
            _ => dx_block::<5, R>(w, dy, dx, j, k, clean),
        }
        R
    }

    /// `dx_s[j..j + 8R] += Σ_o dy_s[o] · W[o, j..j + 8R]` for samples `s = k..k + G`, added in
    /// order `o = 0, 1, …`, the sum left as it was where `dy_s[o]` is zero (a `-0.0` in `dx` stays
    /// `-0.0`): where `clean` ([`no_zeros`] of all the call's `dy` rows, the common case) every
    /// product is added plainly, otherwise through blends. One test per call, not per `o` or per
    /// block: a branch per sample made the compiler keep the accumulators on the stack, and
    /// scalar tests per block took a third of the kernel's time at width 64.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn dx_block<const G: usize, const R: usize>(
        w: &[f32],
        dy: Rows,
        dx: &mut [f32],
        j: usize,
        k: usize,
        clean: bool,
    ) {
        let n = w.len() / dy.len;
        let mut acc = [[_mm256_setzero_ps(); R]; G];
        for (g, a) in acc.iter_mut().enumerate() {
            let src = &dx[(k + g) * n + j..(k + g) * n + j + 8 * R];
            for (r, v) in a.iter_mut().enumerate() {
                *v = _mm256_loadu_ps(src[8 * r..].as_ptr());
            }
        }
        // Through pointers: slices here put bounds checks in the inner loops.
        let mut rows = [std::ptr::null(); G];
        for (g, r) in rows.iter_mut().enumerate() {
            *r = dy.row(k + g).as_ptr();
        }
        assert!(dy.len * n <= w.len() && j + 8 * R <= n);
        let zero = _mm256_setzero_ps();
        // SAFETY (both): `o < dy.len`, so row `o` of `W` and element `o` of each `dy` row lie
        // within the checks above.
        let load_row = |o: usize| {
            let mut wv = [zero; R];
            for (r, v) in wv.iter_mut().enumerate() {
                *v = _mm256_loadu_ps(w.as_ptr().add(o * n + j + 8 * r));
            }
            wv
        };
        if clean {
            for o in 0..dy.len {
                let wv = load_row(o);
                for (a, r) in acc.iter_mut().zip(&rows) {
                    let gv = _mm256_set1_ps(*r.add(o));
                    for (v, wr) in a.iter_mut().zip(&wv) {
                        *v = _mm256_add_ps(*v, _mm256_mul_ps(gv, *wr));
                    }
                }
            }
        } else {
            for o in 0..dy.len {
                let wv = load_row(o);
                for (a, r) in acc.iter_mut().zip(&rows) {
                    let gv = _mm256_set1_ps(*r.add(o));
                    let keep = _mm256_cmp_ps::<_CMP_NEQ_UQ>(gv, zero);
                    for (v, wr) in a.iter_mut().zip(&wv) {
                        *v = _mm256_blendv_ps(*v, _mm256_add_ps(*v, _mm256_mul_ps(gv, *wr)), keep);
                    }
                }
            }
        }
        for (g, a) in acc.iter().enumerate() {
            let dst = &mut dx[(k + g) * n + j..(k + g) * n + j + 8 * R];
            for (r, v) in a.iter().enumerate() {
                _mm256_storeu_ps(dst[8 * r..].as_mut_ptr(), *v);
            }
        }
    }

    /// [`super::weight_grad`]: blocks of `RB` rows × `8·CB` columns of `dW` stay in registers while
    /// the samples of `order` add their products in turn (instead of every sample loading and
    /// storing every row), `db` likewise in blocks of registers; columns past the last multiple of
    /// 8 one element at a time, again in sample order.
    #[target_feature(enable = "avx2")]
    unsafe fn weight_grad(dy: Rows, x: Rows, order: &[usize], dw: &mut [f32], db: &mut [f32]) {
        let (out, n) = (dy.len, x.len);
        let (dw, db) = (&mut dw[..out * n], &mut db[..out]);
        // Every sample's rows lie within `dy` and `x`, so that the blocks may walk them through
        // pointers.
        if let Some(&last) = order.iter().max() {
            assert!(last * x.stride + x.offset + x.len <= x.data.len());
            assert!(last * dy.stride + dy.offset + dy.len <= dy.data.len());
        }
        let full = n - n % 8;
        // Samples a chunk at a time, every block over one chunk before the next, so that the
        // blocks of one column range find the chunk's `x` columns and `dy` lines in L1 and `dW`
        // is loaded and stored once a chunk; each element still receives its products in the
        // order of `order`. The chunk is a list of runs of consecutive samples (the backward
        // pass's order is a time step's samples in turn), which the blocks follow by adding the
        // rows' strides instead of looking each sample up.
        let chunk = (CHUNK_BYTES / (4 * (n + dy.stride))).max(8);
        let mut runs = Vec::new();
        for order in order.chunks(chunk) {
            runs.clear();
            for &s in order {
                match runs.last_mut() {
                    Some((start, len)) if *start + *len == s => *len += 1,
                    _ => runs.push((s, 1)),
                }
            }
            let mut o = 0;
            while regs(out - o) > 0 {
                o += 8 * match regs(out - o) {
                    1 => bias_block::<1>(dy, &runs, db, o),
                    2 => bias_block::<2>(dy, &runs, db, o),
                    3 => bias_block::<3>(dy, &runs, db, o),
                    4 => bias_block::<4>(dy, &runs, db, o),
                    5 => bias_block::<5>(dy, &runs, db, o),
                    _ => bias_block::<6>(dy, &runs, db, o),
                };
            }
            for (o, d) in db.iter_mut().enumerate().skip(o) {
                for &(first, count) in &runs {
                    for s in first..first + count {
                        *d += dy.data[s * dy.stride + dy.offset + o];
                    }
                }
            }
            let clean = no_zeros(dy, order.iter().copied());
            // Bands of 12 rows, every column block of a band before the next band: the chunk's
            // `x` rows and the band's few `dy` lines stay in L1 (column blocks outside bands read
            // whole `dy` rows, 48 KiB a chunk for `W_hh`, from L2 once per column block).
            let mut o = 0;
            while o < out {
                let end = (o + 12).min(out);
                let mut j = 0;
                while j < full {
                    j += match (full - j >= 16, clean) {
                        (true, true) => weight_rows::<6, 2, true>(dy, x, &runs, dw, o..end, j),
                        (true, false) => weight_rows::<6, 2, false>(dy, x, &runs, dw, o..end, j),
                        (false, true) => weight_rows::<12, 1, true>(dy, x, &runs, dw, o..end, j),
                        (false, false) => weight_rows::<12, 1, false>(dy, x, &runs, dw, o..end, j),
                    };
                }
                o = end;
            }
        }
        for o in 0..out {
            for k in full..n {
                let mut v = dw[o * n + k];
                for &s in order {
                    let g = dy.row(s)[o];
                    if g != 0.0 {
                        v += g * x.row(s)[k];
                    }
                }
                dw[o * n + k] = v;
            }
        }
    }

    /// `db[o..o + 8R] += dy_s[o..o + 8R]` for the samples of `runs` in turn, in registers across
    /// them (a sum per sample through memory is a load, an add and a store per 8 outputs); returns
    /// `R`. The caller checked `o + 8R ≤ dy.len`, `db`'s length and the samples' rows.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn bias_block<const R: usize>(
        dy: Rows,
        runs: &[(usize, usize)],
        db: &mut [f32],
        o: usize,
    ) -> usize {
        let dst = &mut db[o..o + 8 * R];
        let mut acc = [_mm256_setzero_ps(); R];
        for (r, a) in acc.iter_mut().enumerate() {
            *a = _mm256_loadu_ps(dst[8 * r..].as_ptr());
        }
        for &(first, count) in runs {
            // SAFETY: as for `weight_block`.
            let mut gp = dy.data.as_ptr().add(first * dy.stride + dy.offset + o);
            for _ in 0..count {
                for (r, a) in acc.iter_mut().enumerate() {
                    *a = _mm256_add_ps(*a, _mm256_loadu_ps(gp.add(8 * r)));
                }
                gp = gp.add(dy.stride);
            }
        }
        for (r, a) in acc.iter().enumerate() {
            _mm256_storeu_ps(dst[8 * r..].as_mut_ptr(), *a);
        }
        R
    }

    /// Columns `j..j + 8·CB` of rows `rows` of [`weight_grad`]: blocks of `RB` rows (12
    /// accumulators: each sample's `CB` loads of `x` and `RB` broadcasts of `dy` serve 12
    /// multiplies and adds), then the rows left in one smaller block (a 6-row block first if `RB`
    /// is 12); returns `8·CB`.
    /// `CLEAN`: [`no_zeros`] of the chunk's `dy` rows, a constant so that the common case's loop
    /// has no test per sample.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn weight_rows<const RB: usize, const CB: usize, const CLEAN: bool>(
        dy: Rows,
        x: Rows,
        runs: &[(usize, usize)],
        dw: &mut [f32],
        rows: std::ops::Range<usize>,
        j: usize,
    ) -> usize {
        let (mut o, out) = (rows.start, rows.end);
        while o + RB <= out {
            weight_block::<RB, CB, CLEAN>(dy, x, runs, dw, o, j);
            o += RB;
        }
        if out - o >= 6 {
            weight_block::<6, CB, CLEAN>(dy, x, runs, dw, o, j);
            o += 6;
        }
        match out - o {
            0 => {}
            1 => weight_block::<1, CB, CLEAN>(dy, x, runs, dw, o, j),
            2 => weight_block::<2, CB, CLEAN>(dy, x, runs, dw, o, j),
            3 => weight_block::<3, CB, CLEAN>(dy, x, runs, dw, o, j),
            4 => weight_block::<4, CB, CLEAN>(dy, x, runs, dw, o, j),
            _ => weight_block::<5, CB, CLEAN>(dy, x, runs, dw, o, j),
        }
        8 * CB
    }

    /// Rows `o..o + RB`, columns `j..j + 8·CB` of [`weight_grad`]: `dW[o, j] += dy_s[o] · x_s[j]`
    /// for the samples of `runs` (`(first, count)` each) in turn, the sum left as it was where
    /// `dy_s[o]` is zero: where `CLEAN` (the common case) every product is added plainly;
    /// otherwise a sample whose `RB` values hold no zero adds plainly and one that does goes
    /// through a blend (zeros come with the data, e.g. a whole
    /// critic row when the value loss is clipped). The caller checked `o + RB ≤ dy.len`,
    /// `j + 8·CB ≤ x.len`, `dw`'s length and that every sample's rows lie within `dy` and `x`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn weight_block<const RB: usize, const CB: usize, const CLEAN: bool>(
        dy: Rows,
        x: Rows,
        runs: &[(usize, usize)],
        dw: &mut [f32],
        o: usize,
        j: usize,
    ) {
        let n = x.len;
        let zero = _mm256_setzero_ps();
        let mut acc = [[zero; CB]; RB];
        for (r, row) in acc.iter_mut().enumerate() {
            let src = &dw[(o + r) * n + j..(o + r) * n + j + 8 * CB];
            for (c, a) in row.iter_mut().enumerate() {
                *a = _mm256_loadu_ps(src[8 * c..].as_ptr());
            }
        }
        for &(first, count) in runs {
            // SAFETY: samples `first..first + count` have rows within `x` and `dy` (checked by
            // the caller), and the block's columns and rows lie within them.
            let mut xp = x.data.as_ptr().add(first * x.stride + x.offset + j);
            let mut gp = dy.data.as_ptr().add(first * dy.stride + dy.offset + o);
            for _ in 0..count {
                let mut xv = [zero; CB];
                for (c, v) in xv.iter_mut().enumerate() {
                    *v = _mm256_loadu_ps(xp.add(8 * c));
                }
                let mut gs = [0.0f32; RB];
                for (r, g) in gs.iter_mut().enumerate() {
                    *g = *gp.add(r);
                }
                if CLEAN || gs.iter().all(|&g| g != 0.0) {
                    for (row, &g) in acc.iter_mut().zip(&gs) {
                        let gv = _mm256_set1_ps(g);
                        for (a, v) in row.iter_mut().zip(&xv) {
                            *a = _mm256_add_ps(*a, _mm256_mul_ps(gv, *v));
                        }
                    }
                } else {
                    for (row, &g) in acc.iter_mut().zip(&gs) {
                        let gv = _mm256_set1_ps(g);
                        let keep = _mm256_cmp_ps::<_CMP_NEQ_UQ>(gv, zero);
                        for (a, v) in row.iter_mut().zip(&xv) {
                            *a = _mm256_blendv_ps(
                                *a,
                                _mm256_add_ps(*a, _mm256_mul_ps(gv, *v)),
                                keep,
                            );
                        }
                    }
                }
                xp = xp.add(x.stride);
                gp = gp.add(dy.stride);
            }
        }
        for (r, row) in acc.iter().enumerate() {
            let dst = &mut dw[(o + r) * n + j..(o + r) * n + j + 8 * CB];
            for (c, a) in row.iter().enumerate() {
                _mm256_storeu_ps(dst[8 * c..].as_mut_ptr(), *a);
            }
        }
    }

    /// `x2 · acc + k` for each of `K` registers, one Horner step of [`tanh8k`] (a multiply, then
    /// an add: no FMA).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn horner<const K: usize>(x2: &[__m256; K], acc: [__m256; K], k: f32) -> [__m256; K] {
        let mut out = acc;
        for (o, (x2, a)) in out.iter_mut().zip(x2.iter().zip(&acc)) {
            *o = _mm256_add_ps(_mm256_mul_ps(*x2, *a), _mm256_set1_ps(k));
        }
        out
    }

    /// [`super::tanh`] of eight lanes in each of `K` registers: the same operations in the same
    /// order. The registers' steps are interleaved, so that `K` independent dependency chains
    /// (≈ 70 cycles each) are in flight at once. The clamp is `max(lo, x)` then `min(hi, ·)`,
    /// which (like `f32::clamp`) passes a NaN through.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn tanh8k<const K: usize>(v: [__m256; K]) -> [__m256; K] {
        let mut x = v;
        let mut x2 = v;
        for ((x, x2), v) in x.iter_mut().zip(x2.iter_mut()).zip(&v) {
            *x = _mm256_min_ps(
                _mm256_set1_ps(7.905_311),
                _mm256_max_ps(_mm256_set1_ps(-7.905_311), *v),
            );
            *x2 = _mm256_mul_ps(*x, *x);
        }
        let mut p = horner(&x2, [_mm256_set1_ps(-2.760_768_5e-16); K], 2.000_188e-13);
        p = horner(&x2, p, -8.604_672e-11);
        p = horner(&x2, p, 5.122_297e-8);
        p = horner(&x2, p, 1.485_722_4e-5);
        p = horner(&x2, p, 6.372_619_3e-4);
        p = horner(&x2, p, 4.893_524_6e-3);
        let mut q = horner(&x2, [_mm256_set1_ps(1.198_258_4e-6); K], 1.185_347_1e-4);
        q = horner(&x2, q, 2.268_434_6e-3);
        q = horner(&x2, q, 4.893_525e-3);
        let mut out = v;
        for (k, o) in out.iter_mut().enumerate() {
            let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), v[k]);
            let small = _mm256_cmp_ps::<_CMP_LT_OQ>(abs, _mm256_set1_ps(4e-4));
            // A small lane's `x` is its `v`, bit for bit (the clamp leaves it as it is). Blending
            // in `v` itself let LLVM turn `tanh_all`'s blend and store into a masked store of the
            // quotients, which AMD CPUs run as microcode: a quarter of `tanh_all`'s time.
            *o = _mm256_blendv_ps(_mm256_div_ps(_mm256_mul_ps(p[k], x[k]), q[k]), x[k], small);
        }
        out
    }

    /// [`tanh8k`] of one register.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn tanh8(v: __m256) -> __m256 {
        tanh8k([v])[0]
    }

    /// [`super::sigmoid`] of eight lanes in each of `K` registers, interleaved as in [`tanh8k`].
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sigmoid8k<const K: usize>(x: [__m256; K]) -> [__m256; K] {
        let half = _mm256_set1_ps(0.5);
        let mut t = x;
        for t in t.iter_mut() {
            *t = _mm256_mul_ps(half, *t);
        }
        let mut out = tanh8k(t);
        for o in out.iter_mut() {
            *o = _mm256_add_ps(half, _mm256_mul_ps(half, *o));
        }
        out
    }

    /// Eight values of `v` from `j` (bounds checked).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn load8(v: &[f32], j: usize) -> __m256 {
        _mm256_loadu_ps(v[j..j + 8].as_ptr())
    }

    /// Stores eight lanes into `v` from `j` (bounds checked).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn store8(v: &mut [f32], j: usize, x: __m256) {
        _mm256_storeu_ps(v[j..j + 8].as_mut_ptr(), x)
    }

    /// [`super::tanh`] of every element: eight at a time, the rest one by one.
    #[target_feature(enable = "avx2")]
    unsafe fn tanh_all(v: &mut [f32]) {
        let full = v.len() - v.len() % 8;
        for j in (0..full).step_by(8) {
            store8(v, j, tanh8(load8(v, j)));
        }
        for x in &mut v[full..] {
            *x = super::tanh(*x);
        }
    }

    /// [`expf::exp`] of every element: four at a time in f64 lanes ([`exp4`]), the rest, and any
    /// four that hold an `|x| ≥ 88`, an infinity or a NaN, by the scalar code.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn exp_all(v: &mut [f32]) {
        let full = v.len() - v.len() % 4;
        for j in (0..full).step_by(4) {
            let x = _mm_loadu_ps(v[j..j + 4].as_ptr());
            let top = _mm_and_si128(
                _mm_srli_epi32::<20>(_mm_castps_si128(x)),
                _mm_set1_epi32(0x7ff),
            );
            let special = _mm_cmpgt_epi32(top, _mm_set1_epi32(SPECIAL_TOP as i32 - 1));
            if _mm_movemask_epi8(special) == 0 {
                _mm_storeu_ps(v[j..j + 4].as_mut_ptr(), exp4(x));
            } else {
                v[j..j + 4].iter_mut().for_each(|e| *e = expf::exp(*e));
            }
        }
        v[full..].iter_mut().for_each(|e| *e = expf::exp(*e));
    }

    /// The general path of [`expf::exp`] for four lanes in `[−103.97, 88.72]`: the same f64
    /// operations in the same order, the table read by a gather.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn exp4(x: __m128) -> __m128 {
        let shift = _mm256_set1_pd(SHIFT);
        let z = _mm256_mul_pd(_mm256_set1_pd(INV_LN2_N), _mm256_cvtps_pd(x));
        let shifted = _mm256_add_pd(z, shift);
        let ki = _mm256_castpd_si256(shifted);
        let r = _mm256_sub_pd(z, _mm256_sub_pd(shifted, shift));
        let i = _mm256_and_si256(ki, _mm256_set1_epi64x(31));
        let t = _mm256_i64gather_epi64::<8>(TABLE.as_ptr().cast::<i64>(), i);
        let s = _mm256_castsi256_pd(_mm256_add_epi64(t, _mm256_slli_epi64::<47>(ki)));
        let cubic = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(C0), r), _mm256_set1_pd(C1));
        let r2 = _mm256_mul_pd(r, r);
        let linear = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(C2), r), _mm256_set1_pd(1.0));
        _mm256_cvtpd_ps(_mm256_mul_pd(
            _mm256_add_pd(_mm256_mul_pd(cubic, r2), linear),
            s,
        ))
    }

    /// [`super::gru_gates`] of every sample of one time step (rows of `3w` in `gi`, `gh`, of `w`
    /// in the rest): eight elements at a time, two such groups interleaved ([`gate_groups`]; the
    /// gates of one group are two dependent chains of `tanh8`, ≈ 140 cycles of latency for ≈ 60 of
    /// work), the elements past the last multiple of 8 of each sample by the scalar code.
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn gru_gates(
        w: usize,
        gi: &[f32],
        gh: &[f32],
        hp: &[f32],
        r: &mut [f32],
        z: &mut [f32],
        n: &mut [f32],
        gh_n: &mut [f32],
        h: &mut [f32],
    ) {
        let samples = hp.len() / w;
        let per = w / 8;
        let groups = samples * per;
        // Group `u`'s first element in a `3w` row and in a `w` row.
        let at = |u: usize| {
            let (s, j) = (u / per, (u % per) * 8);
            (s * 3 * w + j, s * w + j)
        };
        let mut u = 0;
        while u + 2 <= groups {
            let outs = [&mut *r, &mut *z, &mut *n, &mut *gh_n, &mut *h];
            gate_groups(w, gi, gh, hp, outs, [at(u), at(u + 1)]);
            u += 2;
        }
        if u < groups {
            let outs = [&mut *r, &mut *z, &mut *n, &mut *gh_n, &mut *h];
            gate_groups(w, gi, gh, hp, outs, [at(u)]);
        }
        if w % 8 != 0 {
            super::gru_gates_rows(per * 8, w, gi, gh, hp, r, z, n, gh_n, h);
        }
    }

    /// `K` groups of eight elements of [`gru_gates`], group `k` at `at[k]` (its offset in the
    /// `3w` rows, in the `w` rows), each gate's chains of the `K` groups interleaved; the outputs
    /// in the order r, z, n, gh_n, h.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn gate_groups<const K: usize>(
        w: usize,
        gi: &[f32],
        gh: &[f32],
        hp: &[f32],
        [r, z, n, gh_n, h]: [&mut [f32]; 5],
        at: [(usize, usize); K],
    ) {
        let zero = _mm256_setzero_ps();
        let (mut rp, mut zp, mut ghn) = ([zero; K], [zero; K], [zero; K]);
        for (k, &(g, _)) in at.iter().enumerate() {
            rp[k] = _mm256_add_ps(load8(gi, g), load8(gh, g));
            zp[k] = _mm256_add_ps(load8(gi, w + g), load8(gh, w + g));
            ghn[k] = load8(gh, 2 * w + g);
        }
        let rv = sigmoid8k(rp);
        let zv = sigmoid8k(zp);
        let mut np = [zero; K];
        for (k, &(g, _)) in at.iter().enumerate() {
            np[k] = _mm256_add_ps(load8(gi, 2 * w + g), _mm256_mul_ps(rv[k], ghn[k]));
        }
        let nv = tanh8k(np);
        let one = _mm256_set1_ps(1.0);
        for (k, &(_, j)) in at.iter().enumerate() {
            let hv = _mm256_add_ps(
                _mm256_mul_ps(_mm256_sub_ps(one, zv[k]), nv[k]),
                _mm256_mul_ps(zv[k], load8(hp, j)),
            );
            store8(r, j, rv[k]);
            store8(z, j, zv[k]);
            store8(gh_n, j, ghn[k]);
            store8(n, j, nv[k]);
            store8(h, j, hv);
        }
    }

    /// [`super::gru_gates_backward`]: eight elements at a time, the rest by the scalar code.
    #[target_feature(enable = "avx2")]
    unsafe fn gru_gates_backward(
        st: GruStep,
        dh: &[f32],
        dhp: &mut [f32],
        dgi: &mut [f32],
        dgh: &mut [f32],
    ) {
        let w = dh.len();
        let full = w - w % 8;
        let one = _mm256_set1_ps(1.0);
        for k in (0..full).step_by(8) {
            let (g, r, z, n) = (load8(dh, k), load8(st.r, k), load8(st.z, k), load8(st.n, k));
            let dn = _mm256_mul_ps(g, _mm256_sub_ps(one, z));
            let dz = _mm256_mul_ps(g, _mm256_sub_ps(load8(st.h_prev, k), n));
            store8(dhp, k, _mm256_mul_ps(g, z));
            let dn_pre = _mm256_mul_ps(dn, _mm256_sub_ps(one, _mm256_mul_ps(n, n)));
            let dr = _mm256_mul_ps(dn_pre, load8(st.gh_n, k));
            let dr_pre = _mm256_mul_ps(_mm256_mul_ps(dr, r), _mm256_sub_ps(one, r));
            let dz_pre = _mm256_mul_ps(_mm256_mul_ps(dz, z), _mm256_sub_ps(one, z));
            store8(dgi, k, dr_pre);
            store8(dgi, w + k, dz_pre);
            store8(dgi, 2 * w + k, dn_pre);
            store8(dgh, k, dr_pre);
            store8(dgh, w + k, dz_pre);
            store8(dgh, 2 * w + k, _mm256_mul_ps(dn_pre, r));
        }
        super::gru_gates_backward(full, st, dh, dhp, dgi, dgh);
    }
}

/// `tanh` as a 13/6 rational approximation on `[−7.905, 7.905]` (Eigen's float kernel): within
/// 6e-7 of the true value and branch-free, so whole layers vectorise (libm's `tanhf` took a quarter
/// of a PPO update).
#[inline(always)]
fn tanh(v: f32) -> f32 {
    let x = v.clamp(-7.905_311, 7.905_311);
    let x2 = x * x;
    let mut p = x2 * -2.760_768_5e-16 + 2.000_188e-13;
    p = x2 * p + -8.604_672e-11;
    p = x2 * p + 5.122_297e-8;
    p = x2 * p + 1.485_722_4e-5;
    p = x2 * p + 6.372_619_3e-4;
    p = x2 * p + 4.893_524_6e-3;
    p *= x;
    let mut q = x2 * 1.198_258_4e-6 + 1.185_347_1e-4;
    q = x2 * q + 2.268_434_6e-3;
    q = x2 * q + 4.893_525e-3;
    if v.abs() < 4e-4 {
        v
    } else {
        p / q
    }
}

/// `σ(x) = ½ + ½·tanh(x/2)`, vectorisable like [`tanh`].
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    0.5 + 0.5 * tanh(0.5 * x)
}

/// Log-softmax of every row of `n` of `x` into `out`: per row `l − (max + ln Σ exp(l − max))`,
/// the sum in the row's order. The exps of all rows are one [`Kernels::exp_all`] call (in `out`
/// before it is overwritten), so that the AVX2 kernel gets long runs instead of four at a time.
#[inline(always)]
fn log_softmax_rows<K: Kernels>(kern: K, x: &[f32], n: usize, out: &mut [f32]) {
    let row_max = |row: &[f32]| row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for (row, e) in x.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        let max = row_max(row);
        for (e, l) in e.iter_mut().zip(row) {
            *e = l - max;
        }
    }
    kern.exp_all(out);
    for (row, o) in x.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        let sum: f32 = o.iter().sum();
        let lse = row_max(row) + sum.ln();
        for (o, l) in o.iter_mut().zip(row) {
            *o = l - lse;
        }
    }
}

/// Activations of one minibatch kept for the backward pass.
#[derive(Debug, Default)]
struct Cache {
    h_prev: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    gh_n: Vec<f32>,
    h: Vec<f32>,
    a0: Vec<f32>,
    a1: Vec<f32>,
    c0: Vec<f32>,
    c1: Vec<f32>,
    logits: Vec<f32>,
    value: Vec<f32>,
    aux: Vec<f32>,
    /// One aux head's outputs of every sample and their log-softmax (scratch of `aux_forward`).
    head: Vec<f32>,
    head_ls: Vec<f32>,
    /// Per sample: the policy's log-probabilities and probabilities (`m × actions`), the ratio
    /// to the old policy, and of the categorical aux heads (laid out as `aux`) the log-softmax
    /// of their probabilities and its exp (the double softmax loss).
    logp: Vec<f32>,
    probs: Vec<f32>,
    ratio: Vec<f32>,
    aux_q: Vec<f32>,
    aux_eq: Vec<f32>,
    /// Output gradients of every layer per sample, summed into the weight gradients after the
    /// backward pass through time ([`weight_grad`]).
    d_logits: Vec<f32>,
    d_aux: Vec<f32>,
    d_a1: Vec<f32>,
    d_a0: Vec<f32>,
    d_c1: Vec<f32>,
    d_c0: Vec<f32>,
    /// The gradient of `h` from both branches (without the part arriving through time).
    dh: Vec<f32>,
    dgi: Vec<f32>,
    dgh: Vec<f32>,
    /// The samples in the order the backward pass visits them (`t` descending, then `b`).
    order: Vec<usize>,
    /// Pre-activations `W_ih x + b_ih` of every sample and `W_hh h + b_hh` of one time step's.
    gi: Vec<f32>,
    gh: Vec<f32>,
}

impl Cache {
    /// Room for `m` samples, `envs` of them to a time step.
    fn resize(&mut self, m: usize, envs: usize, spec: &ModelSpec, aux_outputs: usize) {
        let h = spec.width;
        for v in [
            &mut self.h_prev,
            &mut self.r,
            &mut self.z,
            &mut self.n,
            &mut self.gh_n,
            &mut self.h,
            &mut self.a0,
            &mut self.a1,
            &mut self.c0,
            &mut self.c1,
            &mut self.d_a1,
            &mut self.d_a0,
            &mut self.d_c1,
            &mut self.d_c0,
            &mut self.dh,
        ] {
            v.resize(m * h, 0.0);
        }
        self.dgi.resize(m * 3 * h, 0.0);
        self.gi.resize(m * 3 * h, 0.0);
        self.gh.resize(envs * 3 * h, 0.0);
        self.dgh.resize(m * 3 * h, 0.0);
        self.logits.resize(m * spec.actions, 0.0);
        self.d_logits.resize(m * spec.actions, 0.0);
        self.value.resize(m, 0.0);
        self.aux.resize(m * aux_outputs, 0.0);
        self.d_aux.resize(m * aux_outputs, 0.0);
        self.head.resize(m * aux_outputs, 0.0);
        self.head_ls.resize(m * aux_outputs, 0.0);
        self.logp.resize(m * spec.actions, 0.0);
        self.probs.resize(m * spec.actions, 0.0);
        self.ratio.resize(m, 0.0);
        self.aux_q.resize(m * aux_outputs, 0.0);
        self.aux_eq.resize(m * aux_outputs, 0.0);
    }
}

/// The native actor-critic: a model spec plus scratch space. Parameters live outside (flat `&[f32]`),
/// so the same struct serves training, analysis and stacked agents.
#[derive(Debug)]
pub struct NativeNet {
    spec: ModelSpec,
    layout: ParamLayout,
    off: Offsets,
    aux_outputs: usize,
    cache: Cache,
    /// The transposed weights of the last call (see [`NativeNet::transpose_into`]) and the
    /// parameters they were made from: a rollout's `act` calls share one set.
    pt: Vec<f32>,
    pt_of: Vec<f32>,
    /// The activations of the last `act` call.
    act_cache: Cache,
}

impl NativeNet {
    pub fn new(spec: ModelSpec) -> Self {
        let layout = spec.layout();
        let off = Offsets::new(&spec, &layout);
        let aux_outputs = spec.aux_heads.iter().map(|h| h.outputs()).sum();
        NativeNet {
            spec,
            layout,
            off,
            aux_outputs,
            cache: Cache::default(),
            pt: Vec::new(),
            pt_of: Vec::new(),
            act_cache: Cache::default(),
        }
    }

    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    pub fn layout(&self) -> &ParamLayout {
        &self.layout
    }

    /// `steps` time steps of `envs` samples each (rows `t · envs + b` of `cache`), with
    /// observations `x` (`steps · envs × obs_dim`) and hidden states `h0` (`envs × width`) before
    /// the first, from transposed weights `pt`: the GRU (§C.1, PyTorch gate order r, z, n), both
    /// MLP branches, logits, values and, with `aux`, the aux heads. With `masks` (`steps × envs`)
    /// each sample's previous state is multiplied by its mask (the caller of `act` masked `h0`).
    /// Only `W_hh` carries the recurrence: the input gates and the layers after the GRU run over
    /// all the samples at once, so that their weights stay in L1 across the minibatch instead of
    /// being evicted by `W_hh` (48 KB at width 64) every step; within a step, layer by layer over
    /// its samples. Each sample's operations are the same whichever samples share a call.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn forward_rows<K: Kernels>(
        &self,
        kern: K,
        pt: &[f32],
        p: &[f32],
        x: &[f32],
        cache: &mut Cache,
        (steps, envs): (usize, usize),
        h0: &[f32],
        masks: Option<&[f32]>,
        aux: bool,
    ) {
        let (i, w, a) = (self.spec.obs_dim, self.spec.width, self.spec.actions);
        let o = &self.off;
        let m = steps * envs;
        kern.affine_rows(
            &pt[o.w_ih..o.w_ih + 3 * w * i],
            &pt[o.b_ih..o.b_ih + 3 * w],
            &x[..m * i],
            &mut cache.gi[..m * 3 * w],
        );
        for t in 0..steps {
            let s0 = t * envs;
            for b in 0..envs {
                let s = s0 + b;
                let prev = if t == 0 {
                    &h0[b * w..(b + 1) * w]
                } else {
                    &cache.h[(s - envs) * w..(s - envs + 1) * w]
                };
                let hp = &mut cache.h_prev[s * w..(s + 1) * w];
                match masks {
                    Some(masks) => {
                        for (d, v) in hp.iter_mut().zip(prev) {
                            *d = v * masks[s];
                        }
                    }
                    None => hp.copy_from_slice(prev),
                }
            }
            kern.affine_rows(
                &pt[o.w_hh..o.w_hh + 3 * w * w],
                &pt[o.b_hh..o.b_hh + 3 * w],
                &cache.h_prev[s0 * w..(s0 + envs) * w],
                &mut cache.gh[..envs * 3 * w],
            );
            let sl = s0 * w..(s0 + envs) * w;
            kern.gru_gates(
                w,
                &cache.gi[s0 * 3 * w..(s0 + envs) * 3 * w],
                &cache.gh[..envs * 3 * w],
                &cache.h_prev[sl.clone()],
                &mut cache.r[sl.clone()],
                &mut cache.z[sl.clone()],
                &mut cache.n[sl.clone()],
                &mut cache.gh_n[sl.clone()],
                &mut cache.h[sl],
            );
        }
        let rows = 0..m * w;
        let layer = |(w_off, b_off): (usize, usize), x: &[f32], out: &mut [f32]| {
            kern.affine_rows(&pt[w_off..w_off + w * w], &pt[b_off..b_off + w], x, out);
            kern.tanh_all(out);
        };
        layer(
            o.actor[0],
            &cache.h[rows.clone()],
            &mut cache.a0[rows.clone()],
        );
        layer(
            o.actor[1],
            &cache.a0[rows.clone()],
            &mut cache.a1[rows.clone()],
        );
        layer(
            o.critic[0],
            &cache.h[rows.clone()],
            &mut cache.c0[rows.clone()],
        );
        layer(
            o.critic[1],
            &cache.c0[rows.clone()],
            &mut cache.c1[rows.clone()],
        );
        let (pw, pb) = o.policy;
        kern.affine_rows(
            &pt[pw..pw + a * w],
            &pt[pb..pb + a],
            &cache.a1[rows],
            &mut cache.logits[..m * a],
        );
        let (vw, vb) = o.value;
        for s in 0..m {
            cache.value[s] = dot(&p[vw..vw + w], &cache.c1[s * w..(s + 1) * w]) + p[vb];
        }
        if aux {
            self.aux_forward(kern, pt, m, cache);
        }
    }

    /// Every weight matrix of `p` transposed (biases as they are) into `t`: the forward pass's
    /// layout. `t` is kept between calls: at width 64 a fresh vector is a new mapping whose pages
    /// fault in on every call. Nothing is done when `p` has the bits of the last call's (`of`).
    fn transpose_into(&self, p: &[f32], t: &mut Vec<f32>, of: &mut Vec<f32>) {
        // 64 values at a time without short-circuits, so that it vectorises; after an update
        // the first chunk differs.
        let same = p.len() == of.len()
            && p.chunks(64).zip(of.chunks(64)).all(|(x, y)| {
                x.iter()
                    .zip(y)
                    .fold(true, |ok, (a, b)| ok & (a.to_bits() == b.to_bits()))
            });
        if same && t.len() == p.len() {
            return;
        }
        of.clear();
        of.extend_from_slice(p);
        t.clear();
        t.extend_from_slice(p);
        for e in &self.layout.entries {
            if let [rows, cols] = e.shape[..] {
                let src = &p[e.offset..e.offset + e.len];
                let dst = &mut t[e.offset..e.offset + e.len];
                // In the order of `dst`: its stores in sequence, the loads strided.
                for (c, col) in dst.chunks_exact_mut(rows).enumerate() {
                    for (r, d) in col.iter_mut().enumerate() {
                        *d = src[r * cols + c];
                    }
                }
            }
        }
    }

    /// Aux head outputs of `m` samples from the final actor layer into `cache.aux`: numeric
    /// values, categorical softmax probabilities. A head at a time over all the samples (a
    /// sample's operations are as one at a time), then into each sample's row.
    #[inline(always)]
    fn aux_forward<K: Kernels>(&self, kern: K, pt: &[f32], m: usize, cache: &mut Cache) {
        let (w, ao) = (self.spec.width, self.aux_outputs);
        let mut at = 0;
        for &(wo, bo, outs, kind) in &self.off.aux {
            let head = &mut cache.head[..m * outs];
            kern.affine_rows(
                &pt[wo..wo + outs * w],
                &pt[bo..bo + outs],
                &cache.a1[..m * w],
                head,
            );
            if let HeadKind::Categorical(_) = kind {
                let ls = &mut cache.head_ls[..m * outs];
                log_softmax_rows(kern, head, outs, ls);
                head.copy_from_slice(ls);
                kern.exp_all(head);
            }
            for (row, h) in cache.aux.chunks_exact_mut(ao).zip(head.chunks_exact(outs)) {
                row[at..at + outs].copy_from_slice(h);
            }
            at += outs;
        }
    }

    /// One acting step for a batch of envs: updates `h` in place (`envs × width`, already masked by
    /// the caller) and writes logits and values (`envs × actions`, `envs`), and with `actor0` the first
    /// actor layer's activations (`envs × width`): the layer the representation analysis reads (§I;
    /// Fig. 1B's teal box).
    pub fn act(
        &mut self,
        p: &[f32],
        obs: &[f32],
        h: &mut [f32],
        logits: &mut [f32],
        values: &mut [f32],
        actor0: Option<&mut [f32]>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(kern) = avx2::Avx2::detect() {
            // SAFETY: `detect` found AVX2 on the running CPU.
            return unsafe { self.act_avx2(kern, p, obs, h, logits, values, actor0) };
        }
        self.act_impl(Scalar, p, obs, h, logits, values, actor0)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn act_avx2(
        &mut self,
        kern: avx2::Avx2,
        p: &[f32],
        obs: &[f32],
        h: &mut [f32],
        logits: &mut [f32],
        values: &mut [f32],
        actor0: Option<&mut [f32]>,
    ) {
        self.act_impl(kern, p, obs, h, logits, values, actor0)
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn act_impl<K: Kernels>(
        &mut self,
        kern: K,
        p: &[f32],
        obs: &[f32],
        h: &mut [f32],
        logits: &mut [f32],
        values: &mut [f32],
        actor0: Option<&mut [f32]>,
    ) {
        let (w, a) = (self.spec.width, self.spec.actions);
        let envs = values.len();
        let (mut pt, mut pt_of) = (
            std::mem::take(&mut self.pt),
            std::mem::take(&mut self.pt_of),
        );
        self.transpose_into(p, &mut pt, &mut pt_of);
        let mut cache = std::mem::take(&mut self.act_cache);
        cache.resize(envs, envs, &self.spec, 0);
        self.forward_rows(kern, &pt, p, obs, &mut cache, (1, envs), h, None, false);
        h[..envs * w].copy_from_slice(&cache.h);
        logits[..envs * a].copy_from_slice(&cache.logits);
        values.copy_from_slice(&cache.value);
        if let Some(out) = actor0 {
            out[..envs * w].copy_from_slice(&cache.a0);
        }
        self.act_cache = cache;
        (self.pt, self.pt_of) = (pt, pt_of);
    }

    /// Forward over a recurrent minibatch, then the loss and its gradient (accumulated into `grad`,
    /// which the caller zeroes). Returns the unweighted loss terms. Uses the AVX2 kernels where the
    /// CPU has them: bit-identical to the scalar ones, and most of a PPO update's time.
    pub fn loss_and_grad(
        &mut self,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        #[cfg(target_arch = "x86_64")]
        if let Some(kern) = avx2::Avx2::detect() {
            // SAFETY: `detect` found AVX2 on the running CPU.
            return unsafe { self.loss_and_grad_avx2(kern, p, mb, cfg, weights, grad) };
        }
        self.loss_and_grad_impl(Scalar, p, mb, cfg, weights, grad)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn loss_and_grad_avx2(
        &mut self,
        kern: avx2::Avx2,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        self.loss_and_grad_impl(kern, p, mb, cfg, weights, grad)
    }

    /// The update's loss and gradient in its five phases: forward through time, every sample's
    /// loss terms and output gradients, both branches' input gradients, the GRU backward through
    /// time, and the weight gradients. Each phase keeps the summation order of the one pass it
    /// replaced, so the bits are those of the scalar reference (`avx2_kernels_are_bit_identical…`).
    #[inline(always)]
    fn loss_and_grad_impl<K: Kernels>(
        &mut self,
        kern: K,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        let m = mb.steps * mb.envs;
        let mut cache = std::mem::take(&mut self.cache);
        cache.resize(m, mb.envs, &self.spec, self.aux_outputs);
        // Forward through time (on transposed weights, see `affine_t`).
        let (mut pt, mut pt_of) = (
            std::mem::take(&mut self.pt),
            std::mem::take(&mut self.pt_of),
        );
        self.transpose_into(p, &mut pt, &mut pt_of);
        self.forward_rows(
            kern,
            &pt,
            p,
            mb.obs,
            &mut cache,
            (mb.steps, mb.envs),
            mb.h0,
            Some(mb.masks),
            true,
        );
        let losses = self.output_gradients(kern, &mut cache, p, mb, cfg, weights, grad);
        self.heads_backward(kern, &mut cache, p, m);
        self.gru_backward(kern, &mut cache, p, mb);
        self.weight_grads(kern, &cache, mb.obs, grad);
        self.cache = cache;
        (self.pt, self.pt_of) = (pt, pt_of);
        losses
    }

    /// The loss terms and every sample's output gradients (logits, aux heads, the value head's
    /// input), sample by sample in the backward pass's order (`t` descending, then `b`), which is
    /// also the order of the sums over samples; the value head's weight gradients are added here
    /// because they are summed in that order. Fills `cache.order`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn output_gradients<K: Kernels>(
        &self,
        kern: K,
        cache: &mut Cache,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        let (w, a, ao) = (self.spec.width, self.spec.actions, self.aux_outputs);
        let m = mb.steps * mb.envs;
        let mf = m as f32;
        let mut losses = Losses::default();
        self.exps(kern, cache, mb, cfg);
        cache.order.clear();
        cache.order.extend(
            (0..mb.steps)
                .rev()
                .flat_map(|t| (0..mb.envs).map(move |b| t * mb.envs + b)),
        );
        let (vw, vb) = self.off.value;
        debug_assert_eq!(cache.order.len(), m);
        for &s in &cache.order {
            let (sa, so) = (s * a..(s + 1) * a, s * ao..(s + 1) * ao);
            policy_terms(
                (&cache.logp[sa.clone()], &cache.probs[sa.clone()]),
                cache.ratio[s],
                &mut cache.d_logits[sa],
                mb,
                s,
                cfg,
                weights,
                &mut losses,
            );
            let dv = value_term(cache.value[s], mb, s, cfg, weights, &mut losses);
            self.aux_terms(
                &cache.aux[so.clone()],
                (&cache.aux_q[so.clone()], &cache.aux_eq[so.clone()]),
                &mut cache.d_aux[so],
                &mb.aux_targets[s * self.off.aux.len()..(s + 1) * self.off.aux.len()],
                mf,
                cfg,
                weights,
                &mut losses,
            );
            let c1 = &cache.c1[s * w..(s + 1) * w];
            let d_c1 = &mut cache.d_c1[s * w..(s + 1) * w];
            for k in 0..w {
                grad[vw + k] += dv * c1[k];
                d_c1[k] = dv * p[vw + k];
            }
            grad[vb] += dv;
        }
        losses
    }

    /// Every exp of the loss terms, over all `m` samples at once (each value by the operations
    /// the loss took sample by sample): the policy's log-softmax, its exp and the ratio
    /// `exp(log π − log π_old)`, and with the double softmax loss the categorical aux heads'
    /// log-softmax of their probabilities and its exp.
    #[inline(always)]
    fn exps<K: Kernels>(&self, kern: K, cache: &mut Cache, mb: &Minibatch, cfg: &LossConfig) {
        let (a, ao) = (self.spec.actions, self.aux_outputs);
        let m = mb.steps * mb.envs;
        log_softmax_rows(kern, &cache.logits[..m * a], a, &mut cache.logp[..m * a]);
        cache.probs[..m * a].copy_from_slice(&cache.logp[..m * a]);
        kern.exp_all(&mut cache.probs[..m * a]);
        for (s, r) in cache.ratio[..m].iter_mut().enumerate() {
            *r = cache.logp[s * a + usize::from(mb.actions[s])] - mb.old_log_probs[s];
        }
        kern.exp_all(&mut cache.ratio[..m]);
        if cfg.categorical != CategoricalLoss::DoubleSoftmax {
            return;
        }
        let mut at = 0;
        for &(_, _, outs, kind) in &self.off.aux {
            if let HeadKind::Categorical(_) = kind {
                let head = &mut cache.head[..m * outs];
                for (h, row) in head.chunks_exact_mut(outs).zip(cache.aux.chunks_exact(ao)) {
                    h.copy_from_slice(&row[at..at + outs]);
                }
                let q = &mut cache.head_ls[..m * outs];
                log_softmax_rows(kern, head, outs, q);
                head.copy_from_slice(q);
                kern.exp_all(head);
                for ((qr, er), (q, e)) in cache
                    .aux_q
                    .chunks_exact_mut(ao)
                    .zip(cache.aux_eq.chunks_exact_mut(ao))
                    .zip(q.chunks_exact(outs).zip(head.chunks_exact(outs)))
                {
                    qr[at..at + outs].copy_from_slice(q);
                    er[at..at + outs].copy_from_slice(e);
                }
            }
            at += outs;
        }
    }

    /// One sample's aux losses (§B.4) and the gradients of its head outputs `out`, given its rows
    /// of `cache.aux_q` and `cache.aux_eq` (read by the double softmax loss).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn aux_terms(
        &self,
        out: &[f32],
        (aux_q, aux_eq): (&[f32], &[f32]),
        daux: &mut [f32],
        targets: &[f32],
        mf: f32,
        cfg: &LossConfig,
        weights: &LossWeights,
        losses: &mut Losses,
    ) {
        let numeric = self.spec.numeric_heads().max(1) as f32;
        let mut at = 0;
        for (k, &(_, _, outs, kind)) in self.off.aux.iter().enumerate() {
            let y = targets[k];
            match kind {
                HeadKind::Numeric => {
                    let e = out[at] - y;
                    let c = cfg.numeric.scale();
                    losses.aux += c * e * e / (mf * numeric);
                    daux[at] = 2.0 * c * e / (mf * numeric) * weights.aux;
                }
                HeadKind::Categorical(_) => {
                    let probs = &out[at..at + outs];
                    let label = y as usize;
                    match cfg.categorical {
                        CategoricalLoss::DoubleSoftmax => {
                            losses.aux -= aux_q[at + label] / mf;
                            let mut dp = [0.0f32; 16];
                            for (c, d) in dp[..outs].iter_mut().enumerate() {
                                let onehot = if c == label { 1.0 } else { 0.0 };
                                *d = (aux_eq[at + c] - onehot) / mf * weights.aux;
                            }
                            let inner: f32 = (0..outs).map(|c| probs[c] * dp[c]).sum();
                            for c in 0..outs {
                                daux[at + c] = probs[c] * (dp[c] - inner);
                            }
                        }
                        CategoricalLoss::Standard => {
                            losses.aux -= probs[label].max(f32::MIN_POSITIVE).ln() / mf;
                            for c in 0..outs {
                                let onehot = if c == label { 1.0 } else { 0.0 };
                                daux[at + c] = (probs[c] - onehot) / mf * weights.aux;
                            }
                        }
                    }
                }
            }
            at += outs;
        }
    }

    /// Both branches' input gradients into `cache.dh`, layer by layer over all `m` samples at once
    /// (nothing flows back into them through time, so each sample's sums are as step by step; the
    /// weights stay in L1 as in the forward pass). The weight gradients follow in
    /// [`NativeNet::weight_grads`].
    #[inline(always)]
    fn heads_backward<K: Kernels>(&self, kern: K, cache: &mut Cache, p: &[f32], m: usize) {
        let (w, a, ao) = (self.spec.width, self.spec.actions, self.aux_outputs);
        let o = &self.off;
        let rows = 0..m * w;
        let d_a1 = &mut cache.d_a1[rows.clone()];
        d_a1.fill(0.0);
        let (pw, _) = o.policy;
        let d_logits = Rows::dense(&cache.d_logits[..m * a], a);
        kern.backward_dx(&p[pw..pw + a * w], d_logits, d_a1);
        let mut at = 0;
        for &(wo, _, outs, _) in &o.aux {
            let d_aux = Rows {
                data: &cache.d_aux[..m * ao],
                stride: ao,
                offset: at,
                len: outs,
            };
            kern.backward_dx(&p[wo..wo + outs * w], d_aux, d_a1);
            at += outs;
        }
        tanh_backward(d_a1, &cache.a1[rows.clone()]);
        let d_a0 = &mut cache.d_a0[rows.clone()];
        d_a0.fill(0.0);
        let (a1w, _) = o.actor[1];
        kern.backward_dx(&p[a1w..a1w + w * w], Rows::dense(d_a1, w), d_a0);
        tanh_backward(d_a0, &cache.a0[rows.clone()]);
        let dh_heads = &mut cache.dh[rows.clone()];
        dh_heads.fill(0.0);
        let (a0w, _) = o.actor[0];
        kern.backward_dx(&p[a0w..a0w + w * w], Rows::dense(d_a0, w), dh_heads);
        let d_c1 = &mut cache.d_c1[rows.clone()];
        tanh_backward(d_c1, &cache.c1[rows.clone()]);
        let d_c0 = &mut cache.d_c0[rows.clone()];
        d_c0.fill(0.0);
        let (c1w, _) = o.critic[1];
        kern.backward_dx(&p[c1w..c1w + w * w], Rows::dense(d_c1, w), d_c0);
        tanh_backward(d_c0, &cache.c0[rows.clone()]);
        let (c0w, _) = o.critic[0];
        kern.backward_dx(&p[c0w..c0w + w * w], Rows::dense(d_c0, w), dh_heads);
    }

    /// Backward through time: the GRU step by step, with the gradient arriving from `t + 1`,
    /// leaving the gates' gradients of every sample in `cache.dgi` and `cache.dgh`.
    #[inline(always)]
    fn gru_backward<K: Kernels>(&self, kern: K, cache: &mut Cache, p: &[f32], mb: &Minibatch) {
        let (w, envs) = (self.spec.width, mb.envs);
        let w_hh = self.off.w_hh;
        let mut dh_next = vec![0.0f32; envs * w];
        let mut dh = vec![0.0f32; envs * w];
        let mut dhp = vec![0.0f32; envs * w];
        for t in (0..mb.steps).rev() {
            let s0 = t * envs;
            let heads = &cache.dh[s0 * w..(s0 + envs) * w];
            for ((d, h), n) in dh.iter_mut().zip(heads).zip(&dh_next) {
                *d = h + n;
            }
            for b in 0..envs {
                let (s, bl) = (s0 + b, b * w..(b + 1) * w);
                let sl = s * w..(s + 1) * w;
                let st = GruStep {
                    r: &cache.r[sl.clone()],
                    z: &cache.z[sl.clone()],
                    n: &cache.n[sl.clone()],
                    gh_n: &cache.gh_n[sl.clone()],
                    h_prev: &cache.h_prev[sl],
                };
                kern.gru_gates_backward(
                    st,
                    &dh[bl.clone()],
                    &mut dhp[bl],
                    &mut cache.dgi[3 * s * w..3 * (s + 1) * w],
                    &mut cache.dgh[3 * s * w..3 * (s + 1) * w],
                );
            }
            let dgh = Rows::dense(&cache.dgh[3 * s0 * w..3 * (s0 + envs) * w], 3 * w);
            kern.backward_dx(&p[w_hh..w_hh + 3 * w * w], dgh, &mut dhp);
            for (b, (d, v)) in dh_next
                .chunks_exact_mut(w)
                .zip(dhp.chunks_exact(w))
                .enumerate()
            {
                let mask = mb.masks[s0 + b];
                for (d, v) in d.iter_mut().zip(v) {
                    *d = v * mask;
                }
            }
        }
    }

    /// Every layer's weight gradients into `grad`, each element's products summed in the order of
    /// `cache.order` (what adding them inside a step-by-step backward pass through time did).
    #[inline(always)]
    fn weight_grads<K: Kernels>(&self, kern: K, cache: &Cache, obs: &[f32], grad: &mut [f32]) {
        let (i, w, a, ao) = (
            self.spec.obs_dim,
            self.spec.width,
            self.spec.actions,
            self.aux_outputs,
        );
        let o = &self.off;
        let order = &cache.order;
        let mut layer = |(w_off, b_off): (usize, usize), dy: Rows, x: Rows| {
            let (gw, gb) = split_two(grad, w_off, dy.len * x.len, b_off, dy.len);
            kern.weight_grad(dy, x, order, gw, gb);
        };
        let (a1, a0, h) = (
            Rows::dense(&cache.a1, w),
            Rows::dense(&cache.a0, w),
            Rows::dense(&cache.h, w),
        );
        layer(o.policy, Rows::dense(&cache.d_logits, a), a1);
        let mut at = 0;
        for &(wo, bo, outs, _) in &o.aux {
            let dy = Rows {
                data: &cache.d_aux,
                stride: ao,
                offset: at,
                len: outs,
            };
            layer((wo, bo), dy, a1);
            at += outs;
        }
        layer(o.actor[1], Rows::dense(&cache.d_a1, w), a0);
        layer(o.actor[0], Rows::dense(&cache.d_a0, w), h);
        layer(
            o.critic[1],
            Rows::dense(&cache.d_c1, w),
            Rows::dense(&cache.c0, w),
        );
        layer(o.critic[0], Rows::dense(&cache.d_c0, w), h);
        layer(
            (o.w_ih, o.b_ih),
            Rows::dense(&cache.dgi, 3 * w),
            Rows::dense(obs, i),
        );
        layer(
            (o.w_hh, o.b_hh),
            Rows::dense(&cache.dgh, 3 * w),
            Rows::dense(&cache.h_prev, w),
        );
    }
}

/// One sample's clipped policy loss, approximate KL, clip fraction and entropy (§D), and the
/// gradient of its logits into `dlogits`, from its log-probabilities, probabilities (`exp(logp)`,
/// once for the entropy and its gradient) and `ratio` (from [`NativeNet::exps`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn policy_terms(
    (logp, probs): (&[f32], &[f32]),
    ratio: f32,
    dlogits: &mut [f32],
    mb: &Minibatch,
    s: usize,
    cfg: &LossConfig,
    weights: &LossWeights,
    losses: &mut Losses,
) {
    let mf = (mb.steps * mb.envs) as f32;
    let act = usize::from(mb.actions[s]);
    let adv = mb.advantages[s];
    let surr1 = ratio * adv;
    let surr2 = ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv;
    losses.policy -= surr1.min(surr2) / mf;
    // The reference's estimator: mean((ρ − 1) − log ρ).
    losses.approx_kl += ((ratio - 1.0) - (logp[act] - mb.old_log_probs[s])) / mf;
    if (ratio - 1.0).abs() > cfg.clip {
        losses.clip_fraction += 1.0 / mf;
    }
    let entropy: f32 = -probs
        .iter()
        .zip(logp.iter())
        .map(|(e, l)| e * l)
        .sum::<f32>();
    losses.entropy += entropy / mf;
    let g_logp = if surr1 <= surr2 {
        -adv * ratio / mf * weights.policy
    } else {
        0.0
    };
    for k in 0..logp.len() {
        let pk = probs[k];
        let onehot = if k == act { 1.0 } else { 0.0 };
        dlogits[k] = g_logp * (onehot - pk) + weights.entropy / mf * pk * (logp[k] + entropy);
    }
}

/// One sample's value loss (§D, clipped around the old value when `cfg.clip_value_loss`) added to
/// `losses`; returns the gradient of the value head's output.
#[inline(always)]
fn value_term(
    v: f32,
    mb: &Minibatch,
    s: usize,
    cfg: &LossConfig,
    weights: &LossWeights,
    losses: &mut Losses,
) -> f32 {
    let mf = (mb.steps * mb.envs) as f32;
    let (v_old, ret) = (mb.old_values[s], mb.returns[s]);
    if cfg.clip_value_loss {
        let delta = v - v_old;
        let v_clip = v_old + delta.clamp(-cfg.clip, cfg.clip);
        let (l1, l2) = ((v - ret) * (v - ret), (v_clip - ret) * (v_clip - ret));
        losses.value += 0.5 * l1.max(l2) / mf;
        let inside = if (-cfg.clip..=cfg.clip).contains(&delta) {
            1.0
        } else {
            0.0
        };
        let g = if l1 > l2 {
            2.0 * (v - ret)
        } else if l2 > l1 {
            2.0 * (v_clip - ret) * inside
        } else {
            (v - ret) + (v_clip - ret) * inside
        };
        0.5 * g / mf * weights.value
    } else {
        losses.value += 0.5 * (v - ret) * (v - ret) / mf;
        (v - ret) / mf * weights.value
    }
}

/// `d ⊙= 1 − y²` (backward of `y = tanh(x)`).
#[inline(always)]
fn tanh_backward(d: &mut [f32], y: &[f32]) {
    for (g, v) in d.iter_mut().zip(y) {
        *g *= 1.0 - v * v;
    }
}

/// Two disjoint mutable windows of `v` (a weight and its bias, `a` before `b`).
#[inline(always)]
fn split_two(
    v: &mut [f32],
    a: usize,
    a_len: usize,
    b: usize,
    b_len: usize,
) -> (&mut [f32], &mut [f32]) {
    debug_assert!(a + a_len <= b);
    let (lo, hi) = v.split_at_mut(b);
    (&mut lo[a..a + a_len], &mut hi[..b_len])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::loss::NumericLoss;

    #[test]
    fn dot_matches_naive_sum() {
        let a: Vec<f32> = (0..27).map(|k| k as f32 * 0.5 - 3.0).collect();
        let b: Vec<f32> = (0..27).map(|k| 1.0 / (k as f32 + 1.0)).collect();
        let naive: f64 = a
            .iter()
            .zip(&b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum();
        assert!((f64::from(dot(&a, &b)) - naive).abs() < 1e-5);
    }

    #[test]
    fn fast_tanh_and_sigmoid_are_within_6e_7() {
        for k in -200_000..=200_000 {
            let x = k as f32 * 1e-4;
            let want = f64::from(x).tanh();
            assert!((f64::from(tanh(x)) - want).abs() < 6e-7, "tanh({x})");
            let s = 1.0 / (1.0 + (-f64::from(x)).exp());
            assert!((f64::from(sigmoid(x)) - s).abs() < 6e-7, "sigmoid({x})");
        }
        assert_eq!(tanh(100.0), tanh(7.905_311));
        assert!((tanh(100.0) - 1.0).abs() < 6e-7);
    }

    /// The bit patterns of `v`, to compare kernels' outputs exactly.
    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|f| f.to_bits()).collect()
    }

    /// Uniform in `[-scale, scale)`.
    fn uniform(rng: &mut crate::maze::rng::FastRng, scale: f32) -> f32 {
        ((rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
    }

    /// The AVX2 kernels against the scalar reference on random weights and minibatches: every loss
    /// term, every gradient element and every acting output must have the same bits.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_kernels_are_bit_identical_to_scalar() {
        use crate::aux_tasks::AuxTask;
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = crate::maze::rng::FastRng::new(7);
        let conditions: [&[AuxTask]; 3] = [
            &[],
            &[AuxTask::FacedWall],
            &[
                AuxTask::GoalDistance,
                AuxTask::QuadrantPosition,
                AuxTask::TerminalPrediction,
            ],
        ];
        let configs = [
            (true, CategoricalLoss::DoubleSoftmax, NumericLoss::HalfMse),
            (false, CategoricalLoss::Standard, NumericLoss::Mse),
        ];
        // 12: the element-wise kernels' scalar tails after one AVX2 block.
        for width in [12, 16, 64] {
            for tasks in conditions {
                for (clip_value_loss, categorical, numeric) in configs {
                    let spec = ModelSpec::for_tasks(width, tasks);
                    let heads = spec.aux_heads.clone();
                    let mut net = NativeNet::new(spec);
                    let p: Vec<f32> = (0..net.layout().total)
                        .map(|_| uniform(&mut rng, 0.6))
                        .collect();
                    let (steps, envs) = (5, 7);
                    let m = steps * envs;
                    let mut draw = |n: usize, scale: f32| -> Vec<f32> {
                        (0..n).map(|_| uniform(&mut rng, scale)).collect()
                    };
                    let obs = draw(m * net.spec().obs_dim, 2.0);
                    let h0 = draw(envs * width, 0.9);
                    let masks: Vec<f32> = draw(m, 1.0)
                        .iter()
                        .map(|v| if *v > 0.7 { 0.0 } else { 1.0 })
                        .collect();
                    let actions: Vec<u8> = draw(m, 1.0)
                        .iter()
                        .map(|v| ((v + 1.0) * 2.0).min(3.0) as u8)
                        .collect();
                    let old_log_probs: Vec<f32> = draw(m, 0.5).iter().map(|v| v - 1.4).collect();
                    let (old_values, returns, advantages) =
                        (draw(m, 1.0), draw(m, 1.0), draw(m, 1.0));
                    let mut aux_targets = vec![0.0f32; m * heads.len()];
                    for (k, t) in aux_targets.iter_mut().enumerate() {
                        let u = uniform(&mut rng, 1.0);
                        *t = match heads[k % heads.len()].kind {
                            HeadKind::Numeric => u,
                            HeadKind::Categorical(c) => {
                                ((u + 1.0) / 2.0 * c as f32).min(c as f32 - 1.0).floor()
                            }
                        };
                    }
                    let mb = Minibatch {
                        steps,
                        envs,
                        obs: &obs,
                        h0: &h0,
                        masks: &masks,
                        actions: &actions,
                        old_log_probs: &old_log_probs,
                        old_values: &old_values,
                        returns: &returns,
                        advantages: &advantages,
                        aux_targets: &aux_targets,
                    };
                    let cfg = LossConfig {
                        clip: 0.2,
                        clip_value_loss,
                        categorical,
                        numeric,
                    };
                    let weights = LossWeights {
                        policy: 1.0,
                        value: 0.5,
                        entropy: 0.01,
                        aux: 1.0,
                    };
                    let mut g_scalar = vec![0.0f32; p.len()];
                    let mut g_avx2 = vec![0.0f32; p.len()];
                    let l_scalar =
                        net.loss_and_grad_impl(Scalar, &p, &mb, &cfg, &weights, &mut g_scalar);
                    // SAFETY: `detect` found AVX2.
                    let l_avx2 = unsafe {
                        net.loss_and_grad_avx2(kern, &p, &mb, &cfg, &weights, &mut g_avx2)
                    };
                    let bits = |l: &Losses| {
                        [
                            l.policy,
                            l.value,
                            l.entropy,
                            l.aux,
                            l.approx_kl,
                            l.clip_fraction,
                        ]
                        .map(f32::to_bits)
                    };
                    let case =
                        format!("width {width}, {tasks:?}, clip_value_loss {clip_value_loss}");
                    assert_eq!(bits(&l_scalar), bits(&l_avx2), "losses, {case}");
                    assert!(g_scalar.iter().any(|g| *g != 0.0), "{case}");
                    for (k, (a, b)) in g_scalar.iter().zip(&g_avx2).enumerate() {
                        assert_eq!(a.to_bits(), b.to_bits(), "grad[{k}], {case}");
                    }

                    let a = net.spec().actions;
                    let obs0 = &obs[..envs * net.spec().obs_dim];
                    let (mut h_s, mut h_v) = (h0.clone(), h0.clone());
                    let (mut lg_s, mut lg_v) = (vec![0.0f32; envs * a], vec![0.0f32; envs * a]);
                    let (mut v_s, mut v_v) = (vec![0.0f32; envs], vec![0.0f32; envs]);
                    let (mut a0_s, mut a0_v) =
                        (vec![0.0f32; envs * width], vec![0.0f32; envs * width]);
                    net.act_impl(
                        Scalar,
                        &p,
                        obs0,
                        &mut h_s,
                        &mut lg_s,
                        &mut v_s,
                        Some(&mut a0_s),
                    );
                    // SAFETY: as above.
                    unsafe {
                        net.act_avx2(
                            kern,
                            &p,
                            obs0,
                            &mut h_v,
                            &mut lg_v,
                            &mut v_v,
                            Some(&mut a0_v),
                        )
                    };
                    for (s, v) in [(&h_s, &h_v), (&lg_s, &lg_v), (&v_s, &v_v), (&a0_s, &a0_v)] {
                        let to_bits =
                            |x: &Vec<f32>| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                        assert_eq!(to_bits(s), to_bits(v), "act, {case}");
                    }
                }
            }
        }
    }

    /// The deferred weight-gradient kernel against the scalar reference where the backward pass
    /// alone would not reach: sizes with column and row tails, exact zeros in `dy` (skipped, so a
    /// `-0.0` already in `dW` stays `-0.0`), a NaN in `dy`, strided rows, a sample order that is
    /// not ascending (scattered, or in runs of consecutive samples as the backward pass visits
    /// them), row counts that leave every smaller last block of 6 and 12 rows and take every
    /// block of `db` (1–6 registers, then a tail), enough samples for several chunks, scattered
    /// zeros in the first ones only (both of a chunk's paths) and whole rows of zeros in all.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_weight_grad_is_bit_identical_to_scalar() {
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = crate::maze::rng::FastRng::new(11);
        for (out, n) in [
            (1, 8),
            (4, 16),
            (7, 13),
            (48, 24),
            (9, 40),
            (3, 64),
            (17, 72),
            (13, 24),
            (23, 8),
            (64, 64),
            (192, 64),
            (24, 16),
            (32, 24),
            (40, 8),
        ] {
            for (samples, runs) in [(23, false), (701, false), (701, true)] {
                let stride = out + 3;
                let mut dy: Vec<f32> = (0..samples * stride)
                    .map(|k| (k, uniform(&mut rng, 1.0)))
                    .map(|(k, v)| {
                        if k < 20 * stride && v.abs() < 0.3 {
                            0.0
                        } else {
                            v
                        }
                    })
                    .collect();
                dy[stride + 2 + out / 2] = f32::NAN;
                // Whole rows of zeros (a clipped value loss's critic rows) in every chunk.
                for s in (3..samples).step_by(50) {
                    dy[s * stride + 2..s * stride + 2 + out].fill(0.0);
                }
                let x: Vec<f32> = (0..samples * n).map(|_| uniform(&mut rng, 2.0)).collect();
                let dy_rows = Rows {
                    data: &dy,
                    stride,
                    offset: 2,
                    len: out,
                };
                let x_rows = Rows::dense(&x, n);
                // Scattered, or the backward pass's order: time steps (of 7 samples here, the
                // last one short) from the last, each step's samples ascending.
                let order: Vec<usize> = if runs {
                    (0..samples.div_ceil(7))
                        .rev()
                        .flat_map(|t| 7 * t..(7 * t + 7).min(samples))
                        .collect()
                } else {
                    (0..samples).map(|k| (k * 7) % samples).collect()
                };
                let mut dw: Vec<f32> = (0..out * n).map(|_| uniform(&mut rng, 1.0)).collect();
                dw[0] = -0.0;
                let mut db: Vec<f32> = (0..out).map(|_| uniform(&mut rng, 1.0)).collect();
                let (mut dw_s, mut db_s) = (dw.clone(), db.clone());
                Scalar.weight_grad(dy_rows, x_rows, &order, &mut dw_s, &mut db_s);
                kern.weight_grad(dy_rows, x_rows, &order, &mut dw, &mut db);
                assert_eq!(bits(&dw_s), bits(&dw), "dW, {out} × {n}, {samples} samples");
                assert_eq!(bits(&db_s), bits(&db), "db, {out} × {n}, {samples} samples");
            }
        }
    }

    /// The batched input-gradient kernel against the scalar reference where the backward pass
    /// alone would not reach: widths with column tails, sample counts that leave a smaller last
    /// register block, exact zeros in `dy` (skipped, so a `-0.0` already in `dx` stays `-0.0`), a
    /// NaN in `dy`, rows free of zeros (the plain path), rows of zeros only, strided rows and
    /// enough samples for several register blocks.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_backward_dx_is_bit_identical_to_scalar() {
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = crate::maze::rng::FastRng::new(13);
        for (out, n) in [
            (1, 8),
            (4, 16),
            (7, 12),
            (48, 16),
            (9, 40),
            (192, 64),
            (3, 72),
        ] {
            for samples in [1, 5, 6, 7, 13, 40] {
                for zeros in [false, true] {
                    let stride = out + 3;
                    let mut dy: Vec<f32> = (0..samples * stride)
                        .map(|_| uniform(&mut rng, 1.0))
                        .map(|v| if zeros && v.abs() < 0.3 { 0.0 } else { v })
                        .collect();
                    if zeros {
                        dy[2 + out / 2] = f32::NAN;
                        // Whole rows of zeros, as a clipped value loss leaves in the critic's.
                        for s in (1..samples).step_by(3) {
                            dy[s * stride + 2..s * stride + 2 + out].fill(0.0);
                        }
                    }
                    let dy_rows = Rows {
                        data: &dy,
                        stride,
                        offset: 2,
                        len: out,
                    };
                    let w: Vec<f32> = (0..out * n).map(|_| uniform(&mut rng, 1.0)).collect();
                    let mut dx: Vec<f32> =
                        (0..samples * n).map(|_| uniform(&mut rng, 1.0)).collect();
                    dx[0] = -0.0;
                    let second = n.min(dx.len() - 1);
                    dx[second] = -0.0;
                    let mut dx_s = dx.clone();
                    Scalar.backward_dx(&w, dy_rows, &mut dx_s);
                    kern.backward_dx(&w, dy_rows, &mut dx);
                    assert_eq!(bits(&dx_s), bits(&dx), "dx, {out} × {n}, {samples} samples");
                }
            }
        }
    }

    /// The AVX2 `affine_rows` against the scalar one for every output count up to 19 (tails of
    /// 1–7 after 0, 1 or 2 full registers, stored four, two and one lanes at a time) and sample
    /// counts up to 6: a tail store that spilled past its row would overwrite the next row's
    /// first outputs, written before it.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_affine_rows_is_bit_identical_to_scalar() {
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = crate::maze::rng::FastRng::new(11);
        for m in 1..=19 {
            for n in [1, 5, 16] {
                for samples in 1..=6 {
                    let wt: Vec<f32> = (0..n * m).map(|_| uniform(&mut rng, 1.0)).collect();
                    let b: Vec<f32> = (0..m).map(|_| uniform(&mut rng, 1.0)).collect();
                    let x: Vec<f32> = (0..samples * n).map(|_| uniform(&mut rng, 2.0)).collect();
                    let (mut want, mut got) = (vec![0.0; samples * m], vec![f32::NAN; samples * m]);
                    Scalar.affine_rows(&wt, &b, &x, &mut want);
                    kern.affine_rows(&wt, &b, &x, &mut got);
                    assert_eq!(
                        bits(&want),
                        bits(&got),
                        "{m} outputs, {n} inputs, {samples} samples"
                    );
                }
            }
        }
    }

    /// The AVX2 `tanh` against the scalar one on a fine grid, the clamp and small-value edges,
    /// zeros, infinities and NaN, with a length that leaves a scalar tail.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_tanh_is_bit_identical_to_scalar() {
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut v: Vec<f32> = (-100_000..=100_000).map(|k| k as f32 * 1e-4).collect();
        v.extend([
            0.0,
            -0.0,
            4e-4,
            -4e-4,
            3.999e-4,
            7.905_311,
            -7.905_311,
            8.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MIN_POSITIVE,
            f32::MAX,
        ]);
        let mut scalar = v.clone();
        Scalar.tanh_all(&mut scalar);
        kern.tanh_all(&mut v);
        for (k, (a, b)) in scalar.iter().zip(&v).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "tanh, element {k}");
        }
    }

    /// The AVX2 `exp_all` against the scalar `expf::exp`, bit for bit: every 1,009th f32 bit
    /// pattern (both signs, every exponent), so that groups of four mix the general path with
    /// infinities, NaNs and `|x| ≥ 88`, plus lengths that leave a tail of 1–3.
    #[test]
    fn avx2_exp_is_bit_identical_to_scalar() {
        let Some(kern) = avx2::Avx2::detect() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut v: Vec<f32> = (0..1u64 << 32)
            .step_by(1009)
            .map(|b| f32::from_bits(b as u32))
            .collect();
        v.extend([
            88.0,
            -88.0,
            88.722_83,
            -103.972_08,
            0.0,
            -0.0,
            1e-45,
            -1e-45,
        ]);
        let general = v.iter().filter(|x| x.abs() < 88.0).count();
        assert!(
            general > v.len() / 3 && general < v.len(),
            "{general} of {}",
            v.len()
        );
        for tail in [0, 1, 2, 3] {
            let len = v.len() - v.len() % 4 - 4 + tail;
            let mut scalar = v[..len].to_vec();
            let mut vector = scalar.clone();
            Scalar.exp_all(&mut scalar);
            kern.exp_all(&mut vector);
            for (k, (a, b)) in scalar.iter().zip(&vector).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "exp({:e}), element {k}", v[k]);
            }
        }
    }

    #[test]
    fn log_softmax_normalises() {
        let mut out = [0.0; 4];
        log_softmax_rows(Scalar, &[1.0, 2.0, 3.0, 1000.0], 4, &mut out);
        let total: f32 = out.iter().map(|l| l.exp()).sum();
        assert!((total - 1.0).abs() < 1e-6);
        assert!(out[3].abs() < 1e-6);
    }
}
