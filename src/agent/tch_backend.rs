//! The tch backend: the same model and losses on libtorch autograd.
//!
//! It is the oracle the native backend is tested against (losses, total and per-term gradients, whole
//! PPO updates) and the place to try new architectures. It reads the same flat parameter vector, so
//! checkpoints load in either backend; the optimiser and gradient clipping are shared Rust code.

use super::loss::{CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch};
use super::model::{HeadKind, ModelSpec, ParamLayout};
use tch::{Kind, Tensor};

/// The actor-critic on libtorch, in `f32` (training) or `f64` (a tighter oracle).
#[derive(Debug)]
pub struct TchNet {
    spec: ModelSpec,
    layout: ParamLayout,
    kind: Kind,
}

struct Outputs {
    logits: Tensor,
    values: Tensor,
    aux: Vec<Tensor>,
    /// The first actor layer's activations.
    actor0: Tensor,
    /// Every affine map of the forward pass.
    uses: Vec<AffineUse>,
}

/// `y = x·Wᵀ + b` with `W = t[weight]`, `b = t[bias]`.
struct AffineUse {
    weight: usize,
    bias: usize,
    x: Tensor,
    y: Tensor,
}

/// The loss terms as tensors of the autograd graph.
struct LossTensors {
    total: Tensor,
    losses: Losses,
}

impl TchNet {
    pub fn new(spec: ModelSpec, kind: Kind) -> Self {
        let layout = spec.layout();
        TchNet { spec, layout, kind }
    }

    fn tensors(&self, p: &[f32], grad: bool) -> Vec<Tensor> {
        self.layout
            .entries
            .iter()
            .map(|e| {
                let shape: Vec<i64> = e.shape.iter().map(|&s| s as i64).collect();
                Tensor::from_slice(&p[e.offset..e.offset + e.len])
                    .to_kind(self.kind)
                    .view(shape.as_slice())
                    .set_requires_grad(grad)
            })
            .collect()
    }

    fn input(&self, v: &[f32], shape: &[i64]) -> Tensor {
        Tensor::from_slice(v).to_kind(self.kind).view(shape)
    }

    /// Forward over `steps` time steps of `envs` envs (time-major), returning per-sample outputs and
    /// the final hidden state.
    fn forward(
        &self,
        t: &[Tensor],
        obs: &Tensor,
        h0: &Tensor,
        masks: &Tensor,
        steps: i64,
    ) -> (Outputs, Tensor) {
        let w = self.spec.width as i64;
        let uses = std::cell::RefCell::new(Vec::new());
        let affine = |x: &Tensor, weight: usize, bias: usize| {
            let y = x.matmul(&t[weight].tr()) + &t[bias];
            uses.borrow_mut().push(AffineUse {
                weight,
                bias,
                x: x.shallow_clone(),
                y: y.shallow_clone(),
            });
            y
        };
        let linear = |x: &Tensor, k: usize| affine(x, k, k + 1);
        let mut h = h0.shallow_clone();
        let mut hs = Vec::with_capacity(steps as usize);
        for s in 0..steps {
            let hp = &h * masks.get(s).unsqueeze(1);
            // weight_ih = t[0], bias_ih = t[2]; weight_hh = t[1], bias_hh = t[3].
            let gi = affine(&obs.get(s), 0, 2);
            let gh = affine(&hp, 1, 3);
            let gi = gi.split(w, 1);
            let gh = gh.split(w, 1);
            let r = (&gi[0] + &gh[0]).sigmoid();
            let z = (&gi[1] + &gh[1]).sigmoid();
            let n = (&gi[2] + &r * &gh[2]).tanh();
            h = (1.0 - &z) * &n + &z * &hp;
            hs.push(h.shallow_clone());
        }
        let hcat = Tensor::cat(&hs, 0);
        let c0 = linear(&hcat, 4).tanh();
        let a0 = linear(&hcat, 6).tanh();
        let c1 = linear(&c0, 8).tanh();
        let a1 = linear(&a0, 10).tanh();
        let values = linear(&c1, 12).squeeze_dim(1);
        let mut aux = Vec::new();
        for (k, head) in self.spec.aux_heads.iter().enumerate() {
            let out = linear(&a1, 14 + 2 * k);
            aux.push(match head.kind {
                HeadKind::Numeric => out,
                HeadKind::Categorical(_) => out.softmax(1, self.kind),
            });
        }
        let pk = 14 + 2 * self.spec.aux_heads.len();
        let logits = linear(&a1, pk);
        (
            Outputs {
                logits,
                values,
                aux,
                actor0: a0,
                uses: uses.into_inner(),
            },
            h,
        )
    }

    /// One acting step for a batch of envs (same contract as the native `act`).
    pub fn act(
        &self,
        p: &[f32],
        obs: &[f32],
        h: &mut [f32],
        logits: &mut [f32],
        values: &mut [f32],
        actor0: Option<&mut [f32]>,
    ) {
        let _guard = tch::no_grad_guard();
        let n = values.len() as i64;
        let (i, w) = (self.spec.obs_dim as i64, self.spec.width as i64);
        let t = self.tensors(p, false);
        let obs = self.input(obs, &[1, n, i]);
        let h0 = self.input(h, &[n, w]);
        let masks = Tensor::ones([1, n], (self.kind, tch::Device::Cpu));
        let (out, h_new) = self.forward(&t, &obs, &h0, &masks, 1);
        h_new.to_kind(Kind::Float).copy_data(h, h.len());
        out.logits
            .to_kind(Kind::Float)
            .copy_data(logits, logits.len());
        out.values
            .to_kind(Kind::Float)
            .copy_data(values, values.len());
        if let Some(a0) = actor0 {
            out.actor0.to_kind(Kind::Float).copy_data(a0, a0.len());
        }
    }

    /// Loss terms and their weighted gradient (accumulated into `grad`) on libtorch autograd.
    pub fn loss_and_grad(
        &self,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        let t = self.tensors(p, true);
        let (loss, _) = self.loss(&t, mb, cfg, weights);
        loss.total.backward();
        for (e, tensor) in self.layout.entries.iter().zip(&t) {
            let g = tensor.grad();
            if g.defined() {
                let mut buf = vec![0.0f32; e.len];
                g.to_kind(Kind::Float).view([-1]).copy_data(&mut buf, e.len);
                for (d, v) in grad[e.offset..e.offset + e.len].iter_mut().zip(&buf) {
                    *d += v;
                }
            }
        }
        loss.losses
    }

    /// For every gradient entry, the magnitude of the sum that forms it: each weight's gradient is
    /// `Σ δᵀx` over the samples (and time steps) where its affine map is used, each bias's `Σ δ`;
    /// this returns `Σ |δ|ᵀ|x|` and `Σ |δ|` (flat layout), with `δ = ∂loss/∂y` at every use.
    ///
    /// Why: a float32 implementation of the same sums is off by at most about `u·√n·Σ|terms|`
    /// (u = 2⁻²⁴; Higham & Mary's probabilistic bound for n terms), however small the sum itself is
    /// after cancellation. Tolerances built on this depend on the data, not on which kernels the CPU
    /// makes libtorch pick.
    pub fn gradient_magnitudes(
        &self,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
    ) -> Vec<f32> {
        let t = self.tensors(p, true);
        let (loss, uses) = self.loss(&t, mb, cfg, weights);
        let ys: Vec<&Tensor> = uses.iter().map(|u| &u.y).collect();
        let deltas = Tensor::run_backward(&[&loss.total], &ys, false, false);
        let _guard = tch::no_grad_guard();
        let mut sums: Vec<Option<Tensor>> = (0..t.len()).map(|_| None).collect();
        let mut add = |k: usize, v: Tensor| {
            sums[k] = Some(match sums[k].take() {
                Some(s) => s + v,
                None => v,
            });
        };
        for (u, d) in uses.iter().zip(&deltas) {
            if !d.defined() {
                continue;
            }
            let d = d.abs();
            add(u.weight, d.tr().matmul(&u.x.abs()));
            add(u.bias, d.sum_dim_intlist(0, false, self.kind));
        }
        let mut out = vec![0.0f32; self.layout.total];
        for (e, s) in self.layout.entries.iter().zip(sums) {
            if let Some(s) = s {
                s.to_kind(Kind::Float)
                    .view([-1])
                    .copy_data(&mut out[e.offset..e.offset + e.len], e.len);
            }
        }
        out
    }

    /// The weighted total loss as a graph over `t`, its terms, and the forward pass's affine maps.
    fn loss(
        &self,
        t: &[Tensor],
        mb: &Minibatch,
        cfg: &LossConfig,
        weights: &LossWeights,
    ) -> (LossTensors, Vec<AffineUse>) {
        let (steps, envs) = (mb.steps as i64, mb.envs as i64);
        let (i, w) = (self.spec.obs_dim as i64, self.spec.width as i64);
        let m = steps * envs;
        let obs = self.input(mb.obs, &[steps, envs, i]);
        let h0 = self.input(mb.h0, &[envs, w]);
        let masks = self.input(mb.masks, &[steps, envs]);
        let (out, _) = self.forward(t, &obs, &h0, &masks, steps);

        let actions =
            Tensor::from_slice(&mb.actions.iter().map(|&a| i64::from(a)).collect::<Vec<_>>())
                .view([m, 1]);
        let logp_all = out.logits.log_softmax(1, self.kind);
        let logp = logp_all.gather(1, &actions, false).squeeze_dim(1);
        let old_logp = self.input(mb.old_log_probs, &[m]);
        let adv = self.input(mb.advantages, &[m]);
        let ratio = (&logp - &old_logp).exp();
        let clip = f64::from(cfg.clip);
        let surr1 = &ratio * &adv;
        let surr2 = ratio.clamp(1.0 - clip, 1.0 + clip) * &adv;
        let policy = -surr1.minimum(&surr2).mean(self.kind);
        let entropy = -(logp_all.exp() * &logp_all)
            .sum_dim_intlist(1, false, self.kind)
            .mean(self.kind);

        let old_v = self.input(mb.old_values, &[m]);
        let ret = self.input(mb.returns, &[m]);
        let value = if cfg.clip_value_loss {
            let v_clip = &old_v + (&out.values - &old_v).clamp(-clip, clip);
            let l1 = (&out.values - &ret).square();
            let l2 = (&v_clip - &ret).square();
            0.5 * l1.maximum(&l2).mean(self.kind)
        } else {
            0.5 * (&out.values - &ret).square().mean(self.kind)
        };

        let heads = self.spec.aux_heads.len() as i64;
        let targets = self.input(mb.aux_targets, &[m, heads.max(1)]);
        let mut numeric_preds = Vec::new();
        let mut numeric_targets = Vec::new();
        let mut aux = Tensor::zeros([], (self.kind, tch::Device::Cpu));
        for (k, head) in self.spec.aux_heads.iter().enumerate() {
            let y = targets.select(1, k as i64);
            match head.kind {
                HeadKind::Numeric => {
                    numeric_preds.push(out.aux[k].shallow_clone());
                    numeric_targets.push(y.unsqueeze(1));
                }
                HeadKind::Categorical(_) => {
                    let labels = y.to_kind(Kind::Int64).unsqueeze(1);
                    let logq = match cfg.categorical {
                        CategoricalLoss::DoubleSoftmax => out.aux[k].log_softmax(1, self.kind),
                        CategoricalLoss::Standard => out.aux[k].log(),
                    };
                    aux -= logq.gather(1, &labels, false).mean(self.kind);
                }
            }
        }
        if !numeric_preds.is_empty() {
            let pred = Tensor::cat(&numeric_preds, 1);
            let tgt = Tensor::cat(&numeric_targets, 1);
            aux += f64::from(cfg.numeric.scale()) * (pred - tgt).square().mean(self.kind);
        }

        let total: Tensor = &value * f64::from(weights.value)
            + &policy * f64::from(weights.policy)
            + &aux * f64::from(weights.aux)
            - &entropy * f64::from(weights.entropy);
        let _guard = tch::no_grad_guard();
        let approx_kl = ((&ratio - 1.0) - (&logp - &old_logp)).mean(self.kind);
        let clip_fraction = ((&ratio - 1.0).abs().gt(clip))
            .to_kind(self.kind)
            .mean(self.kind);
        let scalar = |x: &Tensor| x.double_value(&[]) as f32;
        let losses = Losses {
            policy: scalar(&policy),
            value: scalar(&value),
            entropy: scalar(&entropy),
            aux: scalar(&aux),
            approx_kl: scalar(&approx_kl),
            clip_fraction: scalar(&clip_fraction),
        };
        (LossTensors { total, losses }, out.uses)
    }
}
