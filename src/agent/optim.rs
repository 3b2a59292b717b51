//! Adam (PyTorch semantics) and global gradient-norm clipping, shared by both backends.

/// Adam with bias correction, as `torch.optim.Adam` computes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    pub lr: f32,
    /// The betas as PyTorch holds them (Python floats): its coefficients `1 − β` are computed in f64
    /// and then rounded, which differs from `1 − β` in f32 by up to 1.3e-5 relative for β₂ = 0.999.
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f32,
    pub step: u64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl Adam {
    pub fn new(n: usize, lr: f32, eps: f32) -> Self {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps,
            step: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        w.u64(self.step);
        w.f32s(&self.m);
        w.f32s(&self.v);
    }

    pub fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        self.step = r.u64()?;
        r.f32s_into(&mut self.m)?;
        r.f32s_into(&mut self.v)
    }

    /// `p ← p − lr/(1−β1ᵗ) · m / (√v/√(1−β2ᵗ) + eps)`.
    pub fn update(&mut self, params: &mut [f32], grad: &[f32]) {
        self.step += 1;
        // Scalars in f64 as PyTorch computes them (Python floats), rounded to f32 where they meet
        // the tensors; the tensor arithmetic in f32 in torch.optim.Adam's order.
        let t = self.step as f64;
        let bc1 = 1.0 - self.beta1.powf(t);
        let bc2_sqrt = (1.0 - self.beta2.powf(t)).sqrt() as f32;
        let step_size = (f64::from(self.lr) / bc1) as f32;
        let (w1, b2, w2) = (
            (1.0 - self.beta1) as f32,
            self.beta2 as f32,
            (1.0 - self.beta2) as f32,
        );
        let k = Coefficients {
            w1,
            b2,
            w2,
            bc2_sqrt,
            step_size,
            eps: self.eps,
        };
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            // SAFETY: the running CPU has AVX2.
            return unsafe { step_avx2(k, params, grad, &mut self.m, &mut self.v) };
        }
        step(k, params, grad, &mut self.m, &mut self.v);
    }
}

/// The f32 scalars of one Adam step.
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    w1: f32,
    b2: f32,
    w2: f32,
    bc2_sqrt: f32,
    step_size: f32,
    eps: f32,
}

/// One Adam step over every parameter: element-wise, so the compiler's vectors give the same bits
/// as one element at a time (IEEE `sqrt` and division, no FMA).
#[inline(always)]
fn step(k: Coefficients, params: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, g), m), v) in params.iter_mut().zip(grad).zip(m).zip(v) {
        *m += k.w1 * (g - *m);
        *v = *v * k.b2 + k.w2 * g * g;
        let denom = v.sqrt() / k.bc2_sqrt + k.eps;
        *p -= k.step_size * *m / denom;
    }
}

/// [`step`] in eight-lane vectors: its square roots and divisions are most of an Adam step's time,
/// and AVX2 halves their count against the baseline's four lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_avx2(
    k: Coefficients,
    params: &mut [f32],
    grad: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) {
    step(k, params, grad, m, v)
}

/// Scales `grad` so that its global L2 norm is at most `max_norm` (PyTorch's `clip_grad_norm_`,
/// coefficient `max_norm / (norm + 1e-6)`); returns the norm before clipping.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad
        .iter()
        .map(|g| f64::from(*g) * f64::from(*g))
        .sum::<f64>()
        .sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grad.iter_mut() {
            *g *= coef;
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_adam_step_moves_each_parameter_by_lr() {
        // With bias correction the first step is lr · g/|g| (up to eps).
        let mut adam = Adam::new(3, 0.1, 1e-8);
        let mut p = vec![1.0, 1.0, 1.0];
        adam.update(&mut p, &[0.5, -2.0, 1e-3]);
        for (v, want) in p.iter().zip([0.9, 1.1, 0.9]) {
            assert!((v - want).abs() < 1e-5, "{v}");
        }
    }

    /// Many steps of varied gradients (tiny, huge, zero, the tail past the last eight): the
    /// eight-lane step must give the scalar step's bits for every parameter and moment.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_step_is_bit_identical_to_scalar() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = crate::maze::rng::FastRng::new(7);
        let mut draw =
            |scale: f32| ((rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * scale;
        let n = 1003;
        let k = Coefficients {
            w1: 0.1,
            b2: 0.999,
            w2: 0.001,
            bc2_sqrt: 0.031_622_78,
            step_size: 0.007,
            eps: 1e-5,
        };
        let mut a: Vec<f32> = (0..n).map(|_| draw(2.0)).collect();
        let (mut am, mut av) = (vec![0.0; n], vec![0.0; n]);
        let (mut b, mut bm, mut bv) = (a.clone(), am.clone(), av.clone());
        for round in 0..20 {
            let scale = [1e-30, 1e-6, 1.0, 1e4, 1e30][round % 5];
            let g: Vec<f32> = (0..n)
                .map(|i| if i % 97 == 0 { 0.0 } else { draw(scale) })
                .collect();
            step(k, &mut a, &g, &mut am, &mut av);
            // SAFETY: checked above.
            unsafe { step_avx2(k, &mut b, &g, &mut bm, &mut bv) };
        }
        for (x, y) in [(&a, &b), (&am, &bm), (&av, &bv)] {
            let differ = x
                .iter()
                .zip(y.iter())
                .filter(|(p, q)| p.to_bits() != q.to_bits())
                .count();
            assert_eq!(differ, 0);
        }
        assert!(a.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn clipping_scales_to_max_norm_and_leaves_small_gradients() {
        let mut g = vec![3.0, 4.0];
        assert_eq!(clip_grad_norm(&mut g, 0.5), 5.0);
        assert!((g[0] - 0.3).abs() < 1e-6 && (g[1] - 0.4).abs() < 1e-6);
        let mut small = vec![0.1, 0.1];
        clip_grad_norm(&mut small, 0.5);
        assert_eq!(small, vec![0.1, 0.1]);
    }
}
