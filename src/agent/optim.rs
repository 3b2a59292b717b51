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
        let eps = self.eps;
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            *m += w1 * (g - *m);
            *v = *v * b2 + w2 * g * g;
            let denom = v.sqrt() / bc2_sqrt + eps;
            *p -= step_size * *m / denom;
        }
    }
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
