//! Recurrent PPO with auxiliary tasks, as the paper's runs trained (REFERENCE_SPEC §D, Appendix A).
//!
//! Read top to bottom: [`PpoConfig`] holds every hyper-parameter with the paper's value as default;
//! [`Trainer::new`] builds envs, normaliser, network and optimiser; [`Trainer::train_update`] is one
//! update `j`: collect `T` steps from every env, bootstrap returns, then `epochs × minibatches`
//! clipped-PPO steps over whole env sequences.

use super::model::{HeadKind, ModelSpec};
use super::native::{CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch, NumericLoss};
use super::normalize::VecNormalize;
use super::optim::{clip_grad_norm, Adam};
use super::{Backend, BackendKind};
use crate::aux_tasks::AuxTask;
use crate::maze::rng::FastRng;
use crate::maze::{
    Action, BatchedEnv, EnvConfig, Layout, Revision, RewardShaping, StartRule, Variant, WallColours,
};

/// Every hyper-parameter of a training run. Defaults are the paper's (§D.1, §E.3).
#[derive(Debug, Clone, PartialEq)]
pub struct PpoConfig {
    /// The maze variant (its name labels the run; `layout` is what the env uses).
    pub variant: Variant,
    /// Wall colours and poster: the variant's, unless `wall_colors` / `poster` override them
    /// (the other options of §A.3).
    pub layout: Layout,
    /// Auxiliary tasks of the condition (empty = control).
    pub aux_tasks: Vec<AuxTask>,
    pub start: StartRule,
    pub revision: Revision,
    /// Trial index: seeds the network (`seed`) and env `r` (`seed + r`).
    pub seed: u32,
    pub envs: usize,
    /// Steps per env per update `T` (batch = envs × T).
    pub num_steps: usize,
    pub total_steps: u64,
    pub width: usize,
    pub backend: BackendKind,
    pub lr: f32,
    pub adam_eps: f32,
    pub gamma: f64,
    pub use_gae: bool,
    pub gae_lambda: f64,
    pub clip: f32,
    pub epochs: usize,
    pub minibatches: usize,
    pub value_coef: f32,
    pub entropy_coef: f32,
    pub aux_coef: f32,
    pub max_grad_norm: f32,
    pub clip_value_loss: bool,
    pub categorical_loss: CategoricalLoss,
    pub numeric_loss: NumericLoss,
    /// Save a checkpoint after update `j` when `j % checkpoint_interval == 0` (and after the last).
    pub checkpoint_interval: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            variant: Variant::NorthPoster,
            layout: Variant::NorthPoster.layout(),
            aux_tasks: Vec::new(),
            start: StartRule::Code,
            revision: Revision::Training,
            seed: 0,
            envs: 100,
            num_steps: 16,
            total_steps: 3_000_000,
            width: 16,
            backend: BackendKind::Native,
            lr: 7e-4,
            adam_eps: 1e-5,
            gamma: 0.99,
            use_gae: false,
            gae_lambda: 0.95,
            clip: 0.2,
            epochs: 4,
            minibatches: 10,
            value_coef: 0.5,
            entropy_coef: 0.01,
            aux_coef: 1.0,
            max_grad_norm: 0.5,
            clip_value_loss: true,
            categorical_loss: CategoricalLoss::DoubleSoftmax,
            numeric_loss: NumericLoss::HalfMse,
            checkpoint_interval: 10,
        }
    }
}

/// A configuration that cannot train.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid training parameter `{field}`: {message}")]
pub struct ConfigError {
    pub field: &'static str,
    pub message: String,
}

impl PpoConfig {
    /// Batch size per update.
    pub fn batch(&self) -> usize {
        self.envs * self.num_steps
    }

    /// Number of updates: `total_steps // T // envs`, as the reference computes it.
    pub fn updates(&self) -> usize {
        (self.total_steps / self.num_steps as u64 / self.envs as u64) as usize
    }

    /// Checks every parameter before any work starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, message: String| Err(ConfigError { field, message });
        if self.envs == 0 {
            return err("envs", "must be at least 1".into());
        }
        if self.num_steps == 0 {
            return err("num_steps", "must be at least 1".into());
        }
        if self.width == 0 {
            return err("width", "must be at least 1".into());
        }
        if self.minibatches == 0 || self.envs % self.minibatches != 0 {
            return err(
                "minibatches",
                format!(
                    "{} must divide the number of envs ({}) into equal groups",
                    self.minibatches, self.envs
                ),
            );
        }
        if self.epochs == 0 {
            return err("epochs", "must be at least 1".into());
        }
        if self.updates() == 0 {
            return err(
                "total_steps",
                format!(
                    "{} is less than one batch ({} envs × {} steps)",
                    self.total_steps, self.envs, self.num_steps
                ),
            );
        }
        if self.checkpoint_interval == 0 {
            return err("checkpoint_interval", "must be at least 1".into());
        }
        for (field, v) in [
            ("lr", self.lr),
            ("adam_eps", self.adam_eps),
            ("clip", self.clip),
            ("max_grad_norm", self.max_grad_norm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(field, format!("{v} must be a positive number"));
            }
        }
        for (field, v) in [
            ("value_coef", self.value_coef),
            ("entropy_coef", self.entropy_coef),
            ("aux_coef", self.aux_coef),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(field, format!("{v} must be a non-negative number"));
            }
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return err("gamma", format!("{} must lie in (0, 1]", self.gamma));
        }
        if !(0.0..=1.0).contains(&self.gae_lambda) {
            return err(
                "gae_lambda",
                format!("{} must lie in [0, 1]", self.gae_lambda),
            );
        }
        let rewards = self
            .aux_tasks
            .iter()
            .filter(|t| matches!(t, AuxTask::DistanceReward | AuxTask::ExploreBonus))
            .count();
        if rewards > 1 {
            return err(
                "aux",
                "at most one reward task (distance_reward or explore_bonus) per run".into(),
            );
        }
        Ok(())
    }

    /// Names accepted by [`PpoConfig::set`].
    pub const KEYS: [&'static str; 29] = [
        "variant",
        "wall_colors",
        "poster",
        "aux",
        "start",
        "revision",
        "seed",
        "envs",
        "num_steps",
        "batch_size",
        "total_steps",
        "width",
        "backend",
        "lr",
        "adam_eps",
        "gamma",
        "use_gae",
        "gae_lambda",
        "clip",
        "epochs",
        "minibatches",
        "value_coef",
        "entropy_coef",
        "aux_coef",
        "max_grad_norm",
        "clip_value_loss",
        "categorical_loss",
        "numeric_loss",
        "checkpoint_interval",
    ];

    /// Sets one parameter from text (`--set key=value`, pipeline params). `batch_size` sets
    /// `num_steps = batch_size / envs`.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        let field: &'static str =
            Self::KEYS
                .iter()
                .copied()
                .find(|k| *k == key)
                .ok_or_else(|| ConfigError {
                    field: "set",
                    message: format!(
                        "unknown parameter `{key}`; known: {}",
                        Self::KEYS.join(", ")
                    ),
                })?;
        let bad = |what: &str| ConfigError {
            field,
            message: format!("`{value}` is not {what}"),
        };
        let v = value.trim();
        let int = || parse_count(v).ok_or_else(|| bad("a non-negative integer"));
        let float = || {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad("a number"))
        };
        let boolean = || match v {
            "true" | "1" | "yes" => Ok(true),
            "false" | "0" | "no" => Ok(false),
            _ => Err(bad("true or false")),
        };
        let usize_ = || int().and_then(|n| usize::try_from(n).map_err(|_| bad("a count")));
        match field {
            "variant" => {
                self.variant =
                    v.parse()
                        .map_err(|e: crate::maze::arena::UnknownVariant| ConfigError {
                            field,
                            message: e.to_string(),
                        })?;
                self.layout = self.variant.layout();
            }
            "wall_colors" => {
                self.layout.walls = WallColours::ALL
                    .into_iter()
                    .find(|w| v.parse::<f64>().is_ok_and(|x| x == w.code()))
                    .ok_or_else(|| bad("a wall_colors code (1, 2, 2.5, 3, 3.5 or 4)"))?;
            }
            "poster" => {
                self.layout.poster = match v {
                    "none" => None,
                    side => Some(
                        side.parse()
                            .map_err(|_| bad("none, east, north, west or south"))?,
                    ),
                };
            }
            "aux" => {
                self.aux_tasks = crate::aux_tasks::parse_condition(v).map_err(|e| ConfigError {
                    field,
                    message: e.to_string(),
                })?
            }
            "start" => {
                self.start = match v {
                    "code" => StartRule::Code,
                    "paper_text" => StartRule::PaperText,
                    _ => return Err(bad("a start rule (code or paper_text)")),
                }
            }
            "revision" => {
                self.revision = match v {
                    "training" => Revision::Training,
                    "ppo_aux" => Revision::PpoAux,
                    _ => return Err(bad("a code revision (training or ppo_aux)")),
                }
            }
            "seed" => self.seed = u32::try_from(int()?).map_err(|_| bad("a seed below 2³²"))?,
            "envs" => self.envs = usize_()?,
            "num_steps" => self.num_steps = usize_()?,
            "batch_size" => {
                let b = usize_()?;
                if self.envs == 0 || b % self.envs != 0 || b == 0 {
                    return Err(ConfigError {
                        field,
                        message: format!("{b} is not a positive multiple of envs ({})", self.envs),
                    });
                }
                self.num_steps = b / self.envs;
            }
            "total_steps" => self.total_steps = int()?,
            "width" => self.width = usize_()?,
            "backend" => {
                self.backend = v
                    .parse()
                    .map_err(|e: String| ConfigError { field, message: e })?
            }
            "lr" => self.lr = float()? as f32,
            "adam_eps" => self.adam_eps = float()? as f32,
            "gamma" => self.gamma = float()?,
            "use_gae" => self.use_gae = boolean()?,
            "gae_lambda" => self.gae_lambda = float()?,
            "clip" => self.clip = float()? as f32,
            "epochs" => self.epochs = usize_()?,
            "minibatches" => self.minibatches = usize_()?,
            "value_coef" => self.value_coef = float()? as f32,
            "entropy_coef" => self.entropy_coef = float()? as f32,
            "aux_coef" => self.aux_coef = float()? as f32,
            "max_grad_norm" => self.max_grad_norm = float()? as f32,
            "clip_value_loss" => self.clip_value_loss = boolean()?,
            "categorical_loss" => {
                self.categorical_loss = match v {
                    "double_softmax" => CategoricalLoss::DoubleSoftmax,
                    "standard" => CategoricalLoss::Standard,
                    _ => return Err(bad("double_softmax or standard")),
                }
            }
            "numeric_loss" => {
                self.numeric_loss = match v {
                    "half_mse" => NumericLoss::HalfMse,
                    "mse" => NumericLoss::Mse,
                    _ => return Err(bad("half_mse or mse")),
                }
            }
            "checkpoint_interval" => self.checkpoint_interval = usize_()?,
            _ => unreachable!("every key in KEYS is handled"),
        }
        Ok(())
    }

    /// Order in which `set` calls must be applied: `envs` first (`batch_size` is relative to it),
    /// `variant` first (it resets `wall_colors` and `poster`), the rest as given.
    pub fn set_order(key: &str) -> usize {
        usize::from(key != "envs" && key != "variant")
    }

    /// Every parameter as text, in [`PpoConfig::KEYS`] order (`batch_size` derived), for metadata.
    pub fn to_pairs(&self) -> Vec<(String, String)> {
        let aux = if self.aux_tasks.is_empty() {
            "none".to_string()
        } else {
            self.aux_tasks
                .iter()
                .map(|t| t.name())
                .collect::<Vec<_>>()
                .join("+")
        };
        let start = match self.start {
            StartRule::Code => "code",
            StartRule::PaperText => "paper_text",
        };
        let revision = match self.revision {
            Revision::Training => "training",
            Revision::PpoAux => "ppo_aux",
        };
        let categorical = match self.categorical_loss {
            CategoricalLoss::DoubleSoftmax => "double_softmax",
            CategoricalLoss::Standard => "standard",
        };
        let numeric = match self.numeric_loss {
            NumericLoss::HalfMse => "half_mse",
            NumericLoss::Mse => "mse",
        };
        let backend = match self.backend {
            BackendKind::Native => "native",
            BackendKind::Tch => "tch",
        };
        let values = [
            self.variant.name().to_string(),
            self.layout.walls.code().to_string(),
            self.layout.poster.map_or("none", |p| p.name()).to_string(),
            aux,
            start.into(),
            revision.into(),
            self.seed.to_string(),
            self.envs.to_string(),
            self.num_steps.to_string(),
            self.batch().to_string(),
            self.total_steps.to_string(),
            self.width.to_string(),
            backend.into(),
            self.lr.to_string(),
            self.adam_eps.to_string(),
            self.gamma.to_string(),
            self.use_gae.to_string(),
            self.gae_lambda.to_string(),
            self.clip.to_string(),
            self.epochs.to_string(),
            self.minibatches.to_string(),
            self.value_coef.to_string(),
            self.entropy_coef.to_string(),
            self.aux_coef.to_string(),
            self.max_grad_norm.to_string(),
            self.clip_value_loss.to_string(),
            categorical.into(),
            numeric.into(),
            self.checkpoint_interval.to_string(),
        ];
        Self::KEYS
            .iter()
            .map(|k| k.to_string())
            .zip(values)
            .collect()
    }

    pub fn model_spec(&self) -> ModelSpec {
        ModelSpec::for_tasks(self.width, &self.aux_tasks)
    }

    pub fn env_config(&self) -> EnvConfig {
        let mut c = EnvConfig::new(self.layout);
        c.start = self.start;
        c.revision = self.revision;
        c.reward = RewardShaping::for_condition(&self.aux_tasks);
        c
    }

    fn supervised_tasks(&self) -> Vec<AuxTask> {
        self.model_spec().aux_heads.iter().map(|h| h.task).collect()
    }
}

/// What one update logged (one row of the learning curve).
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateStats {
    pub update: usize,
    /// Environment steps after this update, `(update + 1) · batch`.
    pub env_steps: u64,
    pub episodes: usize,
    /// Mean length of the episodes that finished during this update's rollout (NaN if none).
    pub mean_episode_length: f64,
    pub success_rate: f64,
    /// Means over the `epochs × minibatches` steps.
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// Sum over the `epochs × minibatches` steps (the paper's logged aux loss, §B.4).
    pub aux_loss: f64,
    /// Of the last minibatch.
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub grad_norm: f64,
}

/// A finished training episode with the global step at which it ended (learning curves, §F.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeRecord {
    pub env_step: u64,
    pub length: u32,
    pub ret: f64,
    pub success: bool,
}

/// Rollout storage for `T` steps of `N` envs (time-major).
#[derive(Debug, Clone)]
struct Rollout {
    obs: Vec<f32>,
    hidden: Vec<f32>,
    masks: Vec<f32>,
    actions: Vec<u8>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    returns: Vec<f32>,
    aux_targets: Vec<f32>,
}

/// One training run.
pub struct Trainer {
    pub config: PpoConfig,
    env: BatchedEnv,
    norm: VecNormalize,
    backend: Backend,
    pub params: Vec<f32>,
    adam: Adam,
    rng: FastRng,
    roll: Rollout,
    update: usize,
    env_steps: u64,
    finished: Vec<EpisodeRecord>,
    mb: MinibatchBuffers,
    grad: Vec<f32>,
    heads: Vec<HeadKind>,
    /// Observation size, width and action count (fixed for the run).
    dims: (usize, usize, usize),
}

#[derive(Debug, Clone, Default)]
struct MinibatchBuffers {
    obs: Vec<f32>,
    h0: Vec<f32>,
    masks: Vec<f32>,
    actions: Vec<u8>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    returns: Vec<f32>,
    advantages: Vec<f32>,
    aux: Vec<f32>,
}

impl Trainer {
    pub fn new(config: PpoConfig) -> Result<Trainer, ConfigError> {
        config.validate()?;
        let spec = config.model_spec();
        let dims = (spec.obs_dim, spec.width, spec.actions);
        let tasks = config.supervised_tasks();
        let heads: Vec<HeadKind> = spec.aux_heads.iter().map(|h| h.kind).collect();
        let env = BatchedEnv::new(config.env_config(), config.envs, config.seed, &tasks).map_err(
            |e| ConfigError {
                field: "aux",
                message: e.to_string(),
            },
        )?;
        let (n, t, i, w) = (config.envs, config.num_steps, spec.obs_dim, spec.width);
        let params = spec.layout().init(u64::from(config.seed));
        let adam = Adam::new(params.len(), config.lr, config.adam_eps);
        let mut norm = VecNormalize::new(i, n, config.gamma);
        let mut roll = Rollout {
            obs: vec![0.0; (t + 1) * n * i],
            hidden: vec![0.0; (t + 1) * n * w],
            masks: vec![1.0; (t + 1) * n],
            actions: vec![0; t * n],
            log_probs: vec![0.0; t * n],
            values: vec![0.0; (t + 1) * n],
            rewards: vec![0.0; t * n],
            returns: vec![0.0; (t + 1) * n],
            aux_targets: vec![0.0; t * n * heads.len()],
        };
        norm.reset(&env.obs, &mut roll.obs[..n * i]);
        let grad = vec![0.0; params.len()];
        Ok(Trainer {
            backend: Backend::new(config.backend, spec),
            rng: FastRng::new(u64::from(config.seed) ^ 0x5eed_0fa1_1000),
            config,
            env,
            norm,
            params,
            adam,
            roll,
            update: 0,
            env_steps: 0,
            finished: Vec::new(),
            mb: MinibatchBuffers::default(),
            grad,
            heads,
            dims,
        })
    }

    /// Writes the complete training state at an update boundary: continuing from
    /// [`Trainer::load`] gives bit-identical results to never stopping.
    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        let (n, i, w_) = (
            self.config.envs,
            crate::maze::geometry::OBS_DIM,
            self.config.width,
        );
        w.u64(self.update as u64);
        w.u64(self.env_steps);
        w.f32s(&self.params);
        self.adam.save(w);
        self.rng.save(w);
        self.norm.save(w);
        self.env.save(w);
        w.f32s(&self.roll.obs[..n * i]);
        w.f32s(&self.roll.hidden[..n * w_]);
        w.f32s(&self.roll.masks[..n]);
    }

    /// Restores what [`Trainer::save`] wrote into a trainer built from the same config.
    pub fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        let (n, i, w_) = (
            self.config.envs,
            crate::maze::geometry::OBS_DIM,
            self.config.width,
        );
        self.update = usize::try_from(r.u64()?)
            .map_err(|_| crate::snapshot::SnapshotError("update count".into()))?;
        self.env_steps = r.u64()?;
        r.f32s_into(&mut self.params)?;
        self.adam.load(r)?;
        self.rng = FastRng::load(r)?;
        self.norm.load(r)?;
        self.env.load(r)?;
        r.f32s_into(&mut self.roll.obs[..n * i])?;
        r.f32s_into(&mut self.roll.hidden[..n * w_])?;
        r.f32s_into(&mut self.roll.masks[..n])
    }

    /// Updates done so far.
    pub fn updates_done(&self) -> usize {
        self.update
    }

    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Observation statistics (saved with checkpoints).
    pub fn normalizer(&self) -> &VecNormalize {
        &self.norm
    }

    /// Episodes finished since the last call.
    pub fn take_finished_episodes(&mut self) -> Vec<EpisodeRecord> {
        std::mem::take(&mut self.finished)
    }

    /// Whether a checkpoint is due after update `j` (§D.5).
    pub fn checkpoint_due(&self, j: usize) -> bool {
        j % self.config.checkpoint_interval == 0 || j + 1 == self.config.updates()
    }

    /// Step 1 of an update (§D.3): `T` steps of every env with the current policy.
    fn collect_rollout(&mut self) -> (usize, f64, usize) {
        let (n, t_max) = (self.config.envs, self.config.num_steps);
        let (i, w, a) = self.dims;
        let k = self.heads.len();
        let mut logits = vec![0.0f32; n * a];
        let mut h = vec![0.0f32; n * w];
        let mut actions = vec![Action::Nothing; n];
        let (mut episodes, mut length_sum, mut successes) = (0usize, 0.0f64, 0usize);
        for t in 0..t_max {
            // h_in = h_t · m_t, then one GRU step.
            h.copy_from_slice(&self.roll.hidden[t * n * w..(t + 1) * n * w]);
            for (b, hb) in h.chunks_exact_mut(w).enumerate() {
                let m = self.roll.masks[t * n + b];
                hb.iter_mut().for_each(|v| *v *= m);
            }
            let obs_t = &self.roll.obs[t * n * i..(t + 1) * n * i];
            let values = &mut self.roll.values[t * n..(t + 1) * n];
            self.backend
                .act(&self.params, obs_t, &mut h, &mut logits, values);
            self.roll.hidden[(t + 1) * n * w..(t + 2) * n * w].copy_from_slice(&h);
            for b in 0..n {
                let (act, logp) = sample(&logits[b * a..(b + 1) * a], &mut self.rng);
                actions[b] = Action::ALL[act];
                self.roll.actions[t * n + b] = act as u8;
                self.roll.log_probs[t * n + b] = logp;
            }
            self.env.step(&actions);
            self.env_steps += n as u64;
            let (obs_next, rewards) = {
                let (head, tail) = self.roll.obs.split_at_mut((t + 1) * n * i);
                let _ = head;
                (
                    &mut tail[..n * i],
                    &mut self.roll.rewards[t * n..(t + 1) * n],
                )
            };
            self.norm.step(
                &self.env.obs,
                &self.env.reward,
                &self.env.done,
                obs_next,
                rewards,
            );
            for b in 0..n {
                self.roll.masks[(t + 1) * n + b] = if self.env.done[b] { 0.0 } else { 1.0 };
            }
            self.roll.aux_targets[t * n * k..(t + 1) * n * k].copy_from_slice(&self.env.aux);
            for e in &self.env.finished {
                episodes += 1;
                length_sum += f64::from(e.length);
                successes += usize::from(e.success);
                self.finished.push(EpisodeRecord {
                    env_step: self.env_steps,
                    length: e.length,
                    ret: e.ret,
                    success: e.success,
                });
            }
        }
        (episodes, length_sum, successes)
    }

    /// Step 2 (§D.3): bootstrapped discounted returns (no GAE by default) and normalised advantages.
    fn compute_returns(&mut self) -> Vec<f32> {
        let (n, t_max) = (self.config.envs, self.config.num_steps);
        let (i, w, a) = self.dims;
        let mut h: Vec<f32> = self.roll.hidden[t_max * n * w..].to_vec();
        for (b, hb) in h.chunks_exact_mut(w).enumerate() {
            let m = self.roll.masks[t_max * n + b];
            hb.iter_mut().for_each(|v| *v *= m);
        }
        let mut logits = vec![0.0f32; n * a];
        let obs_t = &self.roll.obs[t_max * n * i..];
        let next_values = &mut self.roll.values[t_max * n..];
        self.backend
            .act(&self.params, obs_t, &mut h, &mut logits, next_values);

        let gamma = self.config.gamma as f32;
        let r = &mut self.roll;
        if self.config.use_gae {
            let lambda = self.config.gae_lambda as f32;
            let mut gae = vec![0.0f32; n];
            for t in (0..t_max).rev() {
                for (b, g) in gae.iter_mut().enumerate() {
                    let s = t * n + b;
                    let next = (t + 1) * n + b;
                    let delta = r.rewards[s] + gamma * r.values[next] * r.masks[next] - r.values[s];
                    *g = delta + gamma * lambda * r.masks[next] * *g;
                    r.returns[s] = *g + r.values[s];
                }
            }
        } else {
            r.returns[t_max * n..].copy_from_slice(&r.values[t_max * n..]);
            for t in (0..t_max).rev() {
                for b in 0..n {
                    let s = t * n + b;
                    let next = (t + 1) * n + b;
                    r.returns[s] = r.returns[next] * gamma * r.masks[next] + r.rewards[s];
                }
            }
        }
        let mut adv: Vec<f32> = (0..t_max * n).map(|s| r.returns[s] - r.values[s]).collect();
        let len = adv.len() as f32;
        let mean = adv.iter().sum::<f32>() / len;
        let var = adv.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / (len - 1.0).max(1.0);
        let std = var.sqrt();
        adv.iter_mut().for_each(|x| *x = (*x - mean) / (std + 1e-5));
        adv
    }

    /// Gathers the whole `T`-step sequences of `envs` into the minibatch buffers.
    fn gather_minibatch(&mut self, envs: &[usize], advantages: &[f32]) {
        let (n, t_max) = (self.config.envs, self.config.num_steps);
        let (i, w, _) = self.dims;
        let k = self.heads.len();
        let b = envs.len();
        let mb = &mut self.mb;
        let r = &self.roll;
        mb.obs.resize(t_max * b * i, 0.0);
        mb.h0.resize(b * w, 0.0);
        for v in [
            &mut mb.masks,
            &mut mb.log_probs,
            &mut mb.values,
            &mut mb.returns,
            &mut mb.advantages,
        ] {
            v.resize(t_max * b, 0.0);
        }
        mb.actions.resize(t_max * b, 0);
        mb.aux.resize(t_max * b * k.max(1), 0.0);
        for (j, &e) in envs.iter().enumerate() {
            mb.h0[j * w..(j + 1) * w].copy_from_slice(&r.hidden[e * w..(e + 1) * w]);
            for t in 0..t_max {
                let (s, d) = (t * n + e, t * b + j);
                mb.obs[d * i..(d + 1) * i].copy_from_slice(&r.obs[s * i..(s + 1) * i]);
                mb.masks[d] = r.masks[s];
                mb.actions[d] = r.actions[s];
                mb.log_probs[d] = r.log_probs[s];
                mb.values[d] = r.values[s];
                mb.returns[d] = r.returns[s];
                mb.advantages[d] = advantages[s];
                mb.aux[d * k..(d + 1) * k].copy_from_slice(&r.aux_targets[s * k..(s + 1) * k]);
            }
        }
    }

    /// One full update `j`: rollout, returns, `epochs × minibatches` PPO steps (§D.4).
    pub fn train_update(&mut self) -> UpdateStats {
        let (episodes, length_sum, successes) = self.collect_rollout();
        let advantages = self.compute_returns();

        let (n, t_max) = (self.config.envs, self.config.num_steps);
        let per_mb = n / self.config.minibatches;
        let cfg = LossConfig {
            clip: self.config.clip,
            clip_value_loss: self.config.clip_value_loss,
            categorical: self.config.categorical_loss,
            numeric: self.config.numeric_loss,
        };
        let weights = LossWeights {
            policy: 1.0,
            value: self.config.value_coef,
            entropy: self.config.entropy_coef,
            aux: if self.heads.is_empty() {
                0.0
            } else {
                self.config.aux_coef
            },
        };
        let mut sums = Losses::default();
        let mut last = Losses::default();
        let mut grad_norm_sum = 0.0f64;
        let mut order: Vec<usize> = (0..n).collect();
        for _ in 0..self.config.epochs {
            shuffle(&mut order, &mut self.rng);
            for group in order.chunks(per_mb) {
                self.gather_minibatch(group, &advantages);
                let mb = &self.mb;
                let minibatch = Minibatch {
                    steps: t_max,
                    envs: group.len(),
                    obs: &mb.obs,
                    h0: &mb.h0,
                    masks: &mb.masks,
                    actions: &mb.actions,
                    old_log_probs: &mb.log_probs,
                    old_values: &mb.values,
                    returns: &mb.returns,
                    advantages: &mb.advantages,
                    aux_targets: &mb.aux,
                };
                self.grad.iter_mut().for_each(|g| *g = 0.0);
                let l = self.backend.loss_and_grad(
                    &self.params,
                    &minibatch,
                    &cfg,
                    &weights,
                    &mut self.grad,
                );
                grad_norm_sum +=
                    f64::from(clip_grad_norm(&mut self.grad, self.config.max_grad_norm));
                self.adam.update(&mut self.params, &self.grad);
                sums.policy += l.policy;
                sums.value += l.value;
                sums.entropy += l.entropy;
                sums.aux += l.aux;
                last = l;
            }
        }
        let steps = (self.config.epochs * self.config.minibatches) as f64;

        // The next rollout continues from where this one stopped.
        let (i, w) = (crate::maze::geometry::OBS_DIM, self.config.width);
        let r = &mut self.roll;
        r.obs.copy_within(t_max * n * i.., 0);
        r.hidden.copy_within(t_max * n * w.., 0);
        r.masks.copy_within(t_max * n.., 0);

        let stats = UpdateStats {
            update: self.update,
            env_steps: self.env_steps,
            episodes,
            mean_episode_length: if episodes > 0 {
                length_sum / episodes as f64
            } else {
                f64::NAN
            },
            success_rate: if episodes > 0 {
                successes as f64 / episodes as f64
            } else {
                f64::NAN
            },
            policy_loss: f64::from(sums.policy) / steps,
            value_loss: f64::from(sums.value) / steps,
            entropy: f64::from(sums.entropy) / steps,
            aux_loss: f64::from(sums.aux),
            approx_kl: f64::from(last.approx_kl),
            clip_fraction: f64::from(last.clip_fraction),
            grad_norm: grad_norm_sum / steps,
        };
        self.update += 1;
        stats
    }
}

/// A non-negative integer written plainly, with `_` separators, or in float notation (`3e6`).
fn parse_count(v: &str) -> Option<u64> {
    let plain = v.replace('_', "");
    plain.parse::<u64>().ok().or_else(|| {
        let f: f64 = plain.parse().ok()?;
        (f.is_finite() && f >= 0.0 && f.fract() == 0.0 && f < 1.8e19).then_some(f as u64)
    })
}

/// Samples an action from `Categorical(logits)`; returns it with its log-probability.
fn sample(logits: &[f32], rng: &mut FastRng) -> (usize, f32) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut probs = [0.0f32; 8];
    let mut sum = 0.0f32;
    for (p, l) in probs.iter_mut().zip(logits) {
        *p = (l - max).exp();
        sum += *p;
    }
    let u = rng.next_f64() as f32 * sum;
    let mut acc = 0.0f32;
    let mut chosen = logits.len() - 1;
    for (k, p) in probs.iter().enumerate().take(logits.len()) {
        acc += p;
        if u < acc {
            chosen = k;
            break;
        }
    }
    (chosen, logits[chosen] - max - sum.ln())
}

/// Fisher–Yates shuffle.
fn shuffle(v: &mut [usize], rng: &mut FastRng) {
    for k in (1..v.len()).rev() {
        let j = rng.below(k as u32 + 1) as usize;
        v.swap(k, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = PpoConfig::default();
        assert_eq!(
            (c.envs, c.num_steps, c.batch(), c.updates()),
            (100, 16, 1600, 1875)
        );
        assert_eq!(
            (c.lr, c.adam_eps, c.clip, c.epochs, c.minibatches),
            (7e-4, 1e-5, 0.2, 4, 10)
        );
        assert_eq!(
            (c.value_coef, c.entropy_coef, c.max_grad_norm, c.aux_coef),
            (0.5, 0.01, 0.5, 1.0)
        );
        assert!(!c.use_gae && c.clip_value_loss);
        let t32 = PpoConfig {
            num_steps: 32,
            ..PpoConfig::default()
        };
        assert_eq!(t32.updates(), 937);
    }

    #[test]
    fn bad_parameters_are_rejected_before_work() {
        let bad = [
            PpoConfig {
                width: 0,
                ..Default::default()
            },
            PpoConfig {
                total_steps: 10,
                ..Default::default()
            },
            PpoConfig {
                minibatches: 7,
                ..Default::default()
            },
            PpoConfig {
                lr: -1.0,
                ..Default::default()
            },
            PpoConfig {
                aux_tasks: vec![AuxTask::DistanceReward, AuxTask::ExploreBonus],
                ..Default::default()
            },
        ];
        let fields: Vec<&str> = bad
            .iter()
            .map(|c| c.validate().unwrap_err().field)
            .collect();
        assert_eq!(
            fields,
            vec!["width", "total_steps", "minibatches", "lr", "aux"]
        );
    }

    #[test]
    fn set_parses_every_key_and_round_trips_through_pairs() {
        let mut c = PpoConfig::default();
        c.set("total_steps", "3e6").unwrap();
        c.set("batch_size", "3200").unwrap();
        c.set("aux", "catfacequad").unwrap();
        c.set("variant", "4wall").unwrap();
        assert_eq!((c.total_steps, c.num_steps), (3_000_000, 32));
        assert_eq!(
            c.aux_tasks,
            vec![AuxTask::FacedWall, AuxTask::QuadrantPosition]
        );
        let mut d = PpoConfig::default();
        for (k, v) in c.to_pairs() {
            d.set(&k, &v).unwrap();
        }
        assert_eq!(c, d);
        c.set("wall_colors", "3.5").unwrap();
        c.set("poster", "south").unwrap();
        assert_eq!(
            c.env_config().layout,
            Layout {
                walls: WallColours::ThreeAsymmetric,
                poster: Some(crate::maze::Side::South)
            }
        );
        let mut e2 = PpoConfig::default();
        for (k, v) in c.to_pairs() {
            e2.set(&k, &v).unwrap();
        }
        assert_eq!(c, e2, "layout overrides survive the round trip");
        assert_eq!(c.set("wall_colors", "5").unwrap_err().field, "wall_colors");
        let e = c.set("learning_rate", "1").unwrap_err().to_string();
        assert!(
            e.contains("unknown parameter `learning_rate`") && e.contains("lr"),
            "{e}"
        );
        assert_eq!(c.set("total_steps", "-5").unwrap_err().field, "total_steps");
        assert_eq!(c.set("aux", "faced_wal").unwrap_err().field, "aux");
        assert_eq!(c.set("batch_size", "150").unwrap_err().field, "batch_size");
    }

    #[test]
    fn sampling_follows_the_softmax() {
        let mut rng = FastRng::new(9);
        let logits = [0.0f32, (2.0f32).ln(), f32::NEG_INFINITY, 0.0];
        let mut counts = [0usize; 4];
        for _ in 0..40_000 {
            let (a, lp) = sample(&logits, &mut rng);
            counts[a] += 1;
            let want = if a == 1 { 0.5f32 } else { 0.25 };
            assert!((lp.exp() - want).abs() < 1e-6);
        }
        assert_eq!(counts[2], 0);
        assert!((19_000..21_000).contains(&counts[1]), "{counts:?}");
    }
}
