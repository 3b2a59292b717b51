//! The agent: a GRU actor-critic (§C), two interchangeable backends over one flat parameter layout,
//! Adam with global gradient-norm clipping, observation/reward normalisation (§D.2) and recurrent PPO
//! with auxiliary tasks (§D, in [`ppo`]); and what runs a trained agent for the analyses:
//! evaluation rollouts from fixed starts ([`evaluate`], §E.1) and the gradient probe ([`probe`], §H.2).

pub mod evaluate;
pub mod expf;
pub mod loss;
pub mod model;
pub mod native;
pub mod normalize;
pub mod optim;
pub mod params;
pub mod policy;
pub mod ppo;
pub mod probe;
pub mod replay;
pub mod run;
#[cfg(feature = "tch")]
pub mod tch_backend;

pub use loss::{CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch, NumericLoss};
pub use model::{AuxHead, HeadKind, ModelSpec, ParamLayout};
pub use native::NativeNet;
#[cfg(feature = "tch")]
pub use tch_backend::TchNet;

/// Which implementation computes forward passes and gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendKind {
    /// Hand-written Rust (the fast default).
    #[default]
    Native,
    /// libtorch autograd through tch.
    Tch,
}

crate::named!(BackendKind, "a backend" {
    Native => "native",
    Tch => "tch",
});
crate::named!(@serde BackendKind);

impl BackendKind {
    /// Whether this build can compute with the backend: tch needs the `tch` feature.
    pub fn available(self) -> Result<(), TchUnavailable> {
        match self {
            BackendKind::Native => Ok(()),
            BackendKind::Tch if cfg!(feature = "tch") => Ok(()),
            BackendKind::Tch => Err(TchUnavailable),
        }
    }
}

/// Asking for the tch backend from a build without the `tch` feature. The name `tch` is still a
/// valid parameter value (pipelines and store keys do not depend on how mwm-pipe was built, and a
/// stored tch result stays readable); only computing with it needs libtorch.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the tch backend needs libtorch, and this mwm-pipe was built without it: \
     run `bash scripts/setup.sh`, then rebuild with `cargo build --release --features tch`"
)]
pub struct TchUnavailable;

/// Sets libtorch's intra-op thread count. Without the `tch` feature there is no libtorch to
/// configure, and nothing to do.
pub fn set_torch_threads(threads: usize) {
    #[cfg(feature = "tch")]
    tch::set_num_threads(i32::try_from(threads).unwrap_or(i32::MAX));
    #[cfg(not(feature = "tch"))]
    let _ = threads;
}

/// A model implementation: acting and loss gradients over a flat parameter vector.
pub enum Backend {
    Native(Box<NativeNet>),
    #[cfg(feature = "tch")]
    Tch(TchNet),
}

impl Backend {
    /// The implementation `kind`; [`TchUnavailable`] for tch in a build without libtorch.
    pub fn new(kind: BackendKind, spec: ModelSpec) -> Result<Backend, TchUnavailable> {
        match kind {
            BackendKind::Native => Ok(Backend::Native(Box::new(NativeNet::new(spec)))),
            #[cfg(feature = "tch")]
            BackendKind::Tch => {
                tch::set_num_threads(1);
                Ok(Backend::Tch(TchNet::new(spec, tch::Kind::Float)))
            }
            #[cfg(not(feature = "tch"))]
            BackendKind::Tch => Err(TchUnavailable),
        }
    }

    /// One step for a batch of envs: `h` (already masked) is updated in place; with `actor0` the
    /// first actor layer's activations are written too.
    pub fn act(
        &mut self,
        p: &[f32],
        obs: &[f32],
        h: &mut [f32],
        logits: &mut [f32],
        values: &mut [f32],
        actor0: Option<&mut [f32]>,
    ) {
        match self {
            Backend::Native(n) => n.act(p, obs, h, logits, values, actor0),
            #[cfg(feature = "tch")]
            Backend::Tch(t) => t.act(p, obs, h, logits, values, actor0),
        }
    }

    /// Loss terms of a minibatch; the weighted gradient is accumulated into `grad`.
    pub fn loss_and_grad(
        &mut self,
        p: &[f32],
        mb: &Minibatch,
        cfg: &LossConfig,
        w: &LossWeights,
        grad: &mut [f32],
    ) -> Losses {
        match self {
            Backend::Native(n) => n.loss_and_grad(p, mb, cfg, w, grad),
            #[cfg(feature = "tch")]
            Backend::Tch(t) => t.loss_and_grad(p, mb, cfg, w, grad),
        }
    }
}
