//! The loss contract both backends implement: what a minibatch holds, which loss variants and
//! weights apply, and the loss terms returned. It lives apart from either backend so that the
//! tch oracle and the native backend (and PPO, which calls them) depend on it, not on each other.

/// How the categorical aux loss treats the head's softmax output (§B.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CategoricalLoss {
    /// What the paper's runs optimised: `CrossEntropyLoss` applied to the softmax probabilities
    /// (a second log-softmax), bounded in `[log(1+e⁻¹), log(1+e)]` for 2 classes.
    #[default]
    DoubleSoftmax,
    /// Ordinary cross-entropy on the head's logits.
    Standard,
}

/// How numeric aux heads are regressed (§B.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NumericLoss {
    /// What the paper's runs optimised: ½·mean squared error over all numeric heads' entries.
    #[default]
    HalfMse,
    /// What the paper's text states: plain mean squared error.
    Mse,
}

impl NumericLoss {
    /// The factor of the mean squared error: one definition for both backends, so that the oracle
    /// and the native loss cannot disagree on it.
    pub(crate) fn scale(self) -> f32 {
        match self {
            NumericLoss::HalfMse => 0.5,
            NumericLoss::Mse => 1.0,
        }
    }
}

/// Constants of the loss (PPO clip, value clipping, aux loss paths).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossConfig {
    pub clip: f32,
    pub clip_value_loss: bool,
    pub categorical: CategoricalLoss,
    pub numeric: NumericLoss,
}

/// Multipliers of the four loss terms; PPO uses `(1, value_coef, entropy_coef, aux_coef)`.
/// Setting all but one to zero gives that term's gradient alone (gradient-cosine analysis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWeights {
    pub policy: f32,
    pub value: f32,
    pub entropy: f32,
    pub aux: f32,
}

/// The loss terms of one minibatch, unweighted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Losses {
    /// `L_π = −mean(min(ρA, clip(ρ)A))`.
    pub policy: f32,
    /// `L_V = ½·mean(max((V − R)², (V_clip − R)²))`.
    pub value: f32,
    /// Mean policy entropy.
    pub entropy: f32,
    /// ½·MSE over numeric heads (averaged) plus cross-entropy per categorical head (summed).
    pub aux: f32,
    /// `mean((ρ − 1) − log ρ)`, the reference's estimator (non-negative, unbiased for KL(old‖new)).
    pub approx_kl: f32,
    /// Fraction of samples whose ratio left `[1 − ε, 1 + ε]`.
    pub clip_fraction: f32,
}

/// A recurrent minibatch: whole `steps`-long sequences of `envs` environments, time-major
/// (`index = t · envs + b`).
#[derive(Debug, Clone, Copy)]
pub struct Minibatch<'a> {
    pub steps: usize,
    pub envs: usize,
    /// `steps × envs × obs_dim`, normalised observations.
    pub obs: &'a [f32],
    /// `envs × width`, hidden state before the first step.
    pub h0: &'a [f32],
    /// `steps × envs`: 0 where the observation starts a new episode.
    pub masks: &'a [f32],
    pub actions: &'a [u8],
    pub old_log_probs: &'a [f32],
    pub old_values: &'a [f32],
    pub returns: &'a [f32],
    pub advantages: &'a [f32],
    /// `steps × envs × aux_heads`: the target value (numeric) or class index (categorical) per head.
    pub aux_targets: &'a [f32],
}
