//! The agent: a GRU actor-critic (§C), two interchangeable backends over one flat parameter layout,
//! Adam with global gradient-norm clipping, observation/reward normalisation (§D.2) and recurrent PPO
//! with auxiliary tasks (§D, in [`ppo`]).

pub mod model;
pub mod native;
pub mod normalize;
pub mod optim;
pub mod params;
pub mod policy;
pub mod ppo;
pub mod replay;
pub mod run;
pub mod tch_backend;

pub use model::{AuxHead, HeadKind, ModelSpec, ParamLayout};
pub use native::{
    CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch, NativeNet, NumericLoss,
};
pub use tch_backend::TchNet;

/// Which implementation computes forward passes and gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// Hand-written Rust (the fast default).
    #[default]
    Native,
    /// libtorch autograd through tch.
    Tch,
}

impl std::str::FromStr for BackendKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "native" => Ok(BackendKind::Native),
            "tch" => Ok(BackendKind::Tch),
            _ => Err(format!("unknown backend `{s}`: expected native or tch")),
        }
    }
}

/// A model implementation: acting and loss gradients over a flat parameter vector.
pub enum Backend {
    Native(Box<NativeNet>),
    Tch(TchNet),
}

impl Backend {
    pub fn new(kind: BackendKind, spec: ModelSpec) -> Backend {
        match kind {
            BackendKind::Native => Backend::Native(Box::new(NativeNet::new(spec))),
            BackendKind::Tch => {
                tch::set_num_threads(1);
                Backend::Tch(TchNet::new(spec, tch::Kind::Float))
            }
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
            Backend::Tch(t) => t.loss_and_grad(p, mb, cfg, w, grad),
        }
    }
}
