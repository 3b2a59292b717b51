//! Recurrent PPO with auxiliary tasks, as the paper's runs trained (REFERENCE_SPEC §D, Appendix A).
//!
//! Read top to bottom: [`PpoConfig`] holds every hyper-parameter (declared, with the paper's values
//! as defaults, in [`super::params`]); [`Trainer::new`] builds envs, normaliser, network and
//! optimiser; [`Trainer::train_update`] is one update `j`: collect `T` steps from every env,
//! bootstrap returns, then `epochs × minibatches` clipped-PPO steps over whole env sequences.

use super::expf;
use super::loss::{LossConfig, LossWeights, Losses, Minibatch};
use super::model::ModelSpec;
use super::normalize::VecNormalize;
use super::optim::{clip_grad_norm, Adam};
use super::params::{ConfigError, PpoConfig};
use super::Backend;
use crate::aux_tasks::AuxTask;
use crate::envs::BatchedEnv;
use crate::maze::rng::FastRng;
use crate::maze::{Action, EnvConfig};

impl PpoConfig {
    /// An upper estimate of the bytes training this config holds at its peak, and the param that
    /// makes most of it (what to lower when it does not fit): the network's copies (weights,
    /// gradients, Adam moments and scratch) and its orthogonal initialisation (f64 QR of a
    /// 3·width × width matrix), every checkpoint kept until the tables are written (three times:
    /// the rows, the Arrow arrays, the Parquet pages), the rollout and its minibatch backward
    /// pass, and the curve and episode tables (an episode takes at least 10 steps).
    pub fn memory_bytes(&self) -> (u64, &'static str) {
        let params = self.model_spec().layout().total as u64;
        let w = self.params.width as u64;
        let network = 8 * 4 * params + 80 * w * w;
        let kept = (self.updates() / self.params.checkpoint_interval.max(1) + 2) as u64;
        let checkpoints = (3 * 4 * params).saturating_mul(kept);
        let rollout = self.batch() as u64 * (16 * w + 100) * 4;
        let tables = self.updates() as u64 * 600 + self.params.total_steps / 10 * 72;
        let parts = [
            (network, "width"),
            (checkpoints, "checkpoint_interval"),
            (rollout, "batch_size"),
            (tables, "total_steps"),
        ];
        let largest = parts
            .iter()
            .max_by_key(|(b, _)| *b)
            .map_or("width", |(_, p)| *p);
        let total = parts
            .iter()
            .fold(64 << 20, |sum: u64, (b, _)| sum.saturating_add(*b));
        (total, largest)
    }

    pub fn model_spec(&self) -> ModelSpec {
        ModelSpec::for_tasks(self.params.width, self.aux_tasks())
    }

    pub fn env_config(&self) -> EnvConfig {
        let mut c = EnvConfig::new(self.layout);
        c.start = self.params.start;
        c.revision = self.params.revision;
        c.reward = crate::aux_tasks::reward_shaping(self.aux_tasks());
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

/// Rollout storage for `T` steps of `N` envs (time-major, `index = t · N + env`), laid out as the
/// reference's `RolloutStorage`: rows `0..=T` of observations, hidden states, masks, values and
/// returns (row `T` is the bootstrap row), rows `0..T` of the rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Storage {
    pub envs: usize,
    pub steps: usize,
    pub obs_dim: usize,
    pub width: usize,
    /// Auxiliary targets per sample (one per supervised head).
    pub heads: usize,
    /// Normalised observations, `(T + 1) × N × obs_dim`.
    pub obs: Vec<f32>,
    /// GRU outputs, unmasked: row `t + 1` is the state after step `t`; row 0 starts the segment.
    pub hidden: Vec<f32>,
    /// `(T + 1) × N`; 0 where the previous step ended an episode.
    pub masks: Vec<f32>,
    pub actions: Vec<u8>,
    pub log_probs: Vec<f32>,
    /// `(T + 1) × N`: row `T` holds the bootstrap value `V(obs[T])`.
    pub values: Vec<f32>,
    /// Normalised rewards, `T × N`.
    pub rewards: Vec<f32>,
    /// `(T + 1) × N`, filled by [`Storage::compute_returns`].
    pub returns: Vec<f32>,
    /// `T × N × heads`.
    pub aux_targets: Vec<f32>,
}

impl Storage {
    pub fn new(envs: usize, steps: usize, obs_dim: usize, width: usize, heads: usize) -> Storage {
        let (n, t) = (envs, steps);
        Storage {
            envs,
            steps,
            obs_dim,
            width,
            heads,
            obs: vec![0.0; (t + 1) * n * obs_dim],
            hidden: vec![0.0; (t + 1) * n * width],
            masks: vec![1.0; (t + 1) * n],
            actions: vec![0; t * n],
            log_probs: vec![0.0; t * n],
            values: vec![0.0; (t + 1) * n],
            rewards: vec![0.0; t * n],
            returns: vec![0.0; (t + 1) * n],
            aux_targets: vec![0.0; t * n * heads],
        }
    }

    /// Step 2 (§D.3), given the bootstrap value in `values[T]`: discounted returns
    /// `R_t = r̃_t + γ·m_{t+1}·R_{t+1}` from `R_T = V_T` (or GAE(λ) returns when `gae_lambda` is set).
    pub fn compute_returns(&mut self, gamma: f32, gae_lambda: Option<f32>) {
        let (n, t_max) = (self.envs, self.steps);
        if let Some(lambda) = gae_lambda {
            let mut gae = vec![0.0f32; n];
            for t in (0..t_max).rev() {
                for (b, g) in gae.iter_mut().enumerate() {
                    let s = t * n + b;
                    let next = (t + 1) * n + b;
                    let delta = self.rewards[s] + gamma * self.values[next] * self.masks[next]
                        - self.values[s];
                    *g = delta + gamma * lambda * self.masks[next] * *g;
                    self.returns[s] = *g + self.values[s];
                }
            }
        } else {
            self.returns[t_max * n..].copy_from_slice(&self.values[t_max * n..]);
            for t in (0..t_max).rev() {
                for b in 0..n {
                    let s = t * n + b;
                    let next = (t + 1) * n + b;
                    self.returns[s] =
                        self.returns[next] * gamma * self.masks[next] + self.rewards[s];
                }
            }
        }
    }

    /// `A = R − V` over the whole batch, normalised by its mean and unbiased std + 1e-5.
    pub fn normalized_advantages(&self) -> Vec<f32> {
        let m = self.steps * self.envs;
        let mut adv: Vec<f32> = (0..m).map(|s| self.returns[s] - self.values[s]).collect();
        let len = m as f32;
        let mean = adv.iter().sum::<f32>() / len;
        let var = adv.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / (len - 1.0).max(1.0);
        let std = var.sqrt();
        adv.iter_mut().for_each(|x| *x = (*x - mean) / (std + 1e-5));
        adv
    }

    /// After an update the next rollout continues where this one stopped: row `T` becomes row 0.
    pub fn advance(&mut self) {
        let (n, t) = (self.envs, self.steps);
        self.obs.copy_within(t * n * self.obs_dim.., 0);
        self.hidden.copy_within(t * n * self.width.., 0);
        self.masks.copy_within(t * n.., 0);
    }

    /// Gathers the whole `T`-step sequences of `envs` into the minibatch buffers.
    fn gather(&self, envs: &[usize], advantages: &[f32], mb: &mut MinibatchBuffers) {
        let (n, t_max, i, w, k) = (self.envs, self.steps, self.obs_dim, self.width, self.heads);
        let b = envs.len();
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
            mb.h0[j * w..(j + 1) * w].copy_from_slice(&self.hidden[e * w..(e + 1) * w]);
            for t in 0..t_max {
                let (s, d) = (t * n + e, t * b + j);
                mb.obs[d * i..(d + 1) * i].copy_from_slice(&self.obs[s * i..(s + 1) * i]);
                mb.masks[d] = self.masks[s];
                mb.actions[d] = self.actions[s];
                mb.log_probs[d] = self.log_probs[s];
                mb.values[d] = self.values[s];
                mb.returns[d] = self.returns[s];
                mb.advantages[d] = advantages[s];
                mb.aux[d * k..(d + 1) * k].copy_from_slice(&self.aux_targets[s * k..(s + 1) * k]);
            }
        }
    }
}

/// The loss and optimiser settings of the PPO phase (§D.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateSettings {
    pub loss: LossConfig,
    pub weights: LossWeights,
    pub max_grad_norm: f32,
}

/// What the PPO phase of one update returned, as the reference's `update()` returns it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhaseLosses {
    /// Means over the `epochs × minibatches` steps.
    pub value: f64,
    pub policy: f64,
    pub entropy: f64,
    /// Sum over the steps (the paper's logged aux loss, §B.4).
    pub aux_sum: f64,
    /// Of the last minibatch.
    pub approx_kl: f64,
    /// One per minibatch step, in order.
    pub clip_fractions: Vec<f32>,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f64,
}

/// Reusable buffers of the PPO phase.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    mb: MinibatchBuffers,
    grad: Vec<f32>,
}

/// Step 3 (§D.4): for each epoch's permutation of the env indices, one clipped-PPO step per group
/// of `envs / minibatches` consecutive entries (each env's whole `T`-step sequence), with global
/// gradient-norm clipping and an Adam step.
#[allow(clippy::too_many_arguments)]
pub fn ppo_epochs(
    backend: &mut Backend,
    params: &mut [f32],
    adam: &mut Adam,
    storage: &Storage,
    advantages: &[f32],
    perms: &[Vec<usize>],
    minibatches: usize,
    settings: &UpdateSettings,
    scratch: &mut Scratch,
) -> PhaseLosses {
    let per_mb = storage.envs / minibatches;
    let mut out = PhaseLosses::default();
    let mut last = Losses::default();
    scratch.grad.resize(params.len(), 0.0);
    for perm in perms {
        for group in perm.chunks(per_mb) {
            storage.gather(group, advantages, &mut scratch.mb);
            let minibatch = scratch.mb.view(storage.steps, group.len());
            scratch.grad.iter_mut().for_each(|g| *g = 0.0);
            let l = backend.loss_and_grad(
                params,
                &minibatch,
                &settings.loss,
                &settings.weights,
                &mut scratch.grad,
            );
            out.grad_norm += f64::from(clip_grad_norm(&mut scratch.grad, settings.max_grad_norm));
            adam.update(params, &scratch.grad);
            out.value += f64::from(l.value);
            out.policy += f64::from(l.policy);
            out.entropy += f64::from(l.entropy);
            out.aux_sum += f64::from(l.aux);
            out.clip_fractions.push(l.clip_fraction);
            last = l;
        }
    }
    let steps = out.clip_fractions.len().max(1) as f64;
    out.value /= steps;
    out.policy /= steps;
    out.entropy /= steps;
    out.grad_norm /= steps;
    out.approx_kl = f64::from(last.approx_kl);
    out
}

/// Where the actions of a rollout come from.
#[derive(Debug, Clone, Copy)]
pub enum ActionSource<'a> {
    /// Sampled from the policy (training).
    Sample,
    /// Given, `T × N` action indices (replaying a recorded rollout); log-probs are the policy's.
    Given(&'a [u8]),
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
    roll: Storage,
    update: usize,
    env_steps: u64,
    finished: Vec<EpisodeRecord>,
    scratch: Scratch,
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

impl MinibatchBuffers {
    /// The gathered sequences as the backend's minibatch.
    fn view(&self, steps: usize, envs: usize) -> Minibatch<'_> {
        Minibatch {
            steps,
            envs,
            obs: &self.obs,
            h0: &self.h0,
            masks: &self.masks,
            actions: &self.actions,
            old_log_probs: &self.log_probs,
            old_values: &self.values,
            returns: &self.returns,
            advantages: &self.advantages,
            aux_targets: &self.aux,
        }
    }
}

impl Trainer {
    pub fn new(config: PpoConfig) -> Result<Trainer, ConfigError> {
        config.validate()?;
        let spec = config.model_spec();
        // Before the envs are built: a build without libtorch refuses tch at once.
        let backend =
            Backend::new(config.params.backend, spec.clone()).map_err(|e| ConfigError {
                field: "backend",
                message: e.to_string(),
            })?;
        let dims = (spec.obs_dim, spec.width, spec.actions);
        let tasks = config.supervised_tasks();
        let env = BatchedEnv::new(
            config.env_config(),
            config.params.envs,
            config.params.seed,
            &tasks,
        )
        .map_err(|e| ConfigError {
            field: "aux",
            message: e.to_string(),
        })?;
        let (n, t, i, w) = (
            config.params.envs,
            config.num_steps,
            spec.obs_dim,
            spec.width,
        );
        let params = spec.layout().init(u64::from(config.params.seed));
        let adam = Adam::new(params.len(), config.params.lr, config.params.adam_eps);
        let mut norm = VecNormalize::new(i, n, config.params.gamma);
        let mut roll = Storage::new(n, t, i, w, spec.aux_heads.len());
        norm.reset(&env.obs, &mut roll.obs[..n * i]);
        Ok(Trainer {
            backend,
            rng: FastRng::new(u64::from(config.params.seed) ^ 0x5eed_0fa1_1000),
            config,
            env,
            norm,
            params,
            adam,
            roll,
            update: 0,
            env_steps: 0,
            finished: Vec::new(),
            scratch: Scratch::default(),
            dims,
        })
    }

    /// Writes the complete training state at an update boundary: continuing from
    /// [`Trainer::load`] gives bit-identical results to never stopping.
    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        let (n, i, w_) = (
            self.config.params.envs,
            crate::maze::geometry::OBS_DIM,
            self.config.params.width,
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
            self.config.params.envs,
            crate::maze::geometry::OBS_DIM,
            self.config.params.width,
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
        j % self.config.params.checkpoint_interval == 0 || j + 1 == self.config.updates()
    }

    /// Step 1 of an update (§D.3): `T` steps of every env with the current policy.
    fn collect_rollout(&mut self, source: ActionSource) -> (usize, f64, usize) {
        let (n, t_max) = (self.config.params.envs, self.config.num_steps);
        let (i, w, a) = self.dims;
        let k = self.roll.heads;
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
                .act(&self.params, obs_t, &mut h, &mut logits, values, None);
            self.roll.hidden[(t + 1) * n * w..(t + 2) * n * w].copy_from_slice(&h);
            for b in 0..n {
                let lg = &logits[b * a..(b + 1) * a];
                let (act, logp) = match source {
                    ActionSource::Sample => sample(lg, &mut self.rng),
                    ActionSource::Given(given) => {
                        let act = usize::from(given[t * n + b]);
                        (act, log_prob(lg, act))
                    }
                };
                actions[b] = Action::ALL[act];
                self.roll.actions[t * n + b] = act as u8;
                self.roll.log_probs[t * n + b] = logp;
            }
            self.env.step(&actions);
            self.env_steps += n as u64;
            let obs_next = &mut self.roll.obs[(t + 1) * n * i..(t + 2) * n * i];
            let rewards = &mut self.roll.rewards[t * n..(t + 1) * n];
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

    /// Step 2 (§D.3): the bootstrap value `V(obs[T], h[T]·m[T])`, returns and normalised advantages.
    fn compute_returns(&mut self) -> Vec<f32> {
        let (n, t_max) = (self.config.params.envs, self.config.num_steps);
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
            .act(&self.params, obs_t, &mut h, &mut logits, next_values, None);
        let gae = self
            .config
            .params
            .use_gae
            .then_some(self.config.params.gae_lambda as f32);
        self.roll
            .compute_returns(self.config.params.gamma as f32, gae);
        self.roll.normalized_advantages()
    }

    /// The loss and optimiser settings of this run's PPO phase.
    pub fn update_settings(&self) -> UpdateSettings {
        UpdateSettings {
            loss: LossConfig {
                clip: self.config.params.clip,
                clip_value_loss: self.config.params.clip_value_loss,
                categorical: self.config.params.categorical_loss,
                numeric: self.config.params.numeric_loss,
            },
            weights: LossWeights {
                policy: 1.0,
                value: self.config.params.value_coef,
                entropy: self.config.params.entropy_coef,
                aux: if self.roll.heads == 0 {
                    0.0
                } else {
                    self.config.params.aux_coef
                },
            },
            max_grad_norm: self.config.params.max_grad_norm,
        }
    }

    /// One full update `j`: rollout, returns, `epochs × minibatches` PPO steps (§D.4).
    pub fn train_update(&mut self) -> UpdateStats {
        let (episodes, length_sum, successes) = self.collect_rollout(ActionSource::Sample);
        let advantages = self.compute_returns();
        let mut order: Vec<usize> = (0..self.config.params.envs).collect();
        let perms: Vec<Vec<usize>> = (0..self.config.params.epochs)
            .map(|_| {
                shuffle(&mut order, &mut self.rng);
                order.clone()
            })
            .collect();
        let settings = self.update_settings();
        let phase = ppo_epochs(
            &mut self.backend,
            &mut self.params,
            &mut self.adam,
            &self.roll,
            &advantages,
            &perms,
            self.config.params.minibatches,
            &settings,
            &mut self.scratch,
        );
        self.roll.advance();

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
            policy_loss: phase.policy,
            value_loss: phase.value,
            entropy: phase.entropy,
            aux_loss: phase.aux_sum,
            approx_kl: phase.approx_kl,
            clip_fraction: phase.clip_fractions.last().map_or(0.0, |&c| f64::from(c)),
            grad_norm: phase.grad_norm,
        };
        self.update += 1;
        stats
    }

    /// Collects one rollout with the current weights but the given `T × N` actions and moves on to
    /// the next, without a PPO update: replays a rollout recorded by the reference, whose weights the
    /// caller sets in [`Trainer::params`] before each call. `start_hidden` (`N × width`) replaces the
    /// hidden states the rollout starts from, carried over from the previous one: the caller passes
    /// the recorded ones when the previous rollout was not replayed with the weights that ran it.
    pub fn replay_rollout(
        &mut self,
        actions: &[u8],
        start_hidden: Option<&[f32]>,
    ) -> Result<&Storage, ConfigError> {
        let (n, t) = (self.config.params.envs, self.config.num_steps);
        if actions.len() != n * t || actions.iter().any(|&a| usize::from(a) >= self.dims.2) {
            return Err(ConfigError {
                field: "actions",
                message: format!(
                    "expected {t} × {n} action indices below {}, got {} values",
                    self.dims.2,
                    actions.len()
                ),
            });
        }
        if self.update > 0 {
            self.roll.advance();
        }
        if let Some(h) = start_hidden {
            let w = self.dims.1;
            if h.len() != n * w {
                return Err(ConfigError {
                    field: "start_hidden",
                    message: format!("expected {n} × {w} values, got {}", h.len()),
                });
            }
            self.roll.hidden[..n * w].copy_from_slice(h);
        }
        self.collect_rollout(ActionSource::Given(actions));
        self.update += 1;
        Ok(&self.roll)
    }
}

/// One gradient wanted from a probe batch (§H.2): the loss weights, and how the batch is altered
/// first.
#[derive(Debug, Clone, PartialEq)]
pub struct GradientRequest {
    pub weights: LossWeights,
    /// Zero every normalised reward at or above this before the returns are computed (the
    /// "pure bonus" gradient of reward tasks: goal rewards removed).
    pub drop_rewards_from: Option<f32>,
    /// Aux-target columns set to 0 (the original TP gradients had no TP targets attached).
    pub zero_targets: Vec<usize>,
}

/// Gradient analysis (§H.2): the trainer's envs, normaliser and network, driven by checkpoint
/// weights instead of updates. No optimiser step is ever taken.
impl Trainer {
    /// A checkpoint's weights and observation statistics into the running envs; the statistics
    /// keep updating from there (training-mode normalisation), the return statistics carry on.
    pub fn load_policy(&mut self, params: &[f32], obs_rms: &super::normalize::RunningMeanStd) {
        self.params.copy_from_slice(params);
        self.norm.obs_rms = obs_rms.clone();
    }

    /// New rollout storage of `steps` steps, continuing the envs where they are. `carry` keeps
    /// the hidden states and masks of the last row; otherwise they start at zero and one (a new
    /// checkpoint). The first observations are the envs' current ones, normalised now.
    pub fn restart_rollouts(&mut self, steps: usize, carry: bool) {
        let (n, i, w, k) = (
            self.config.params.envs,
            self.dims.0,
            self.dims.1,
            self.roll.heads,
        );
        let old = std::mem::replace(&mut self.roll, Storage::new(n, steps, i, w, k));
        if carry {
            let t = old.steps;
            self.roll.hidden[..n * w].copy_from_slice(&old.hidden[t * n * w..]);
            self.roll.masks[..n].copy_from_slice(&old.masks[t * n..]);
        }
        super::normalize::normalize_obs(
            &self.norm.obs_rms,
            &self.env.obs,
            &mut self.roll.obs[..n * i],
        );
        self.config.num_steps = steps;
    }

    /// One stochastic rollout of the storage's length, then per request the gradient of its
    /// weighted loss over the whole batch as one minibatch (returns without GAE unless the run
    /// used it, advantages normalised per batch). Returns the gradients and the batch's normalised
    /// rewards; the next call continues where this rollout stopped.
    pub fn probe_gradients(&mut self, requests: &[GradientRequest]) -> (Vec<Vec<f32>>, Vec<f32>) {
        self.collect_rollout(ActionSource::Sample);
        self.compute_returns();
        let rewards = self.roll.rewards.clone();
        let targets = self.roll.aux_targets.clone();
        let gae = self
            .config
            .params
            .use_gae
            .then_some(self.config.params.gae_lambda as f32);
        let settings = self.update_settings();
        let all: Vec<usize> = (0..self.config.params.envs).collect();
        let mut grads = Vec::with_capacity(requests.len());
        for req in requests {
            if let Some(limit) = req.drop_rewards_from {
                self.roll
                    .rewards
                    .iter_mut()
                    .filter(|r| **r >= limit)
                    .for_each(|r| *r = 0.0);
            }
            let k = self.roll.heads;
            for &c in &req.zero_targets {
                self.roll
                    .aux_targets
                    .iter_mut()
                    .skip(c)
                    .step_by(k.max(1))
                    .for_each(|v| *v = 0.0);
            }
            self.roll
                .compute_returns(self.config.params.gamma as f32, gae);
            let advantages = self.roll.normalized_advantages();
            self.roll.gather(&all, &advantages, &mut self.scratch.mb);
            let minibatch = self
                .scratch
                .mb
                .view(self.roll.steps, self.config.params.envs);
            let mut g = vec![0.0f32; self.params.len()];
            self.backend.loss_and_grad(
                &self.params,
                &minibatch,
                &settings.loss,
                &req.weights,
                &mut g,
            );
            grads.push(g);
            self.roll.rewards.copy_from_slice(&rewards);
            self.roll.aux_targets.copy_from_slice(&targets);
        }
        self.roll.advance();
        self.finished.clear();
        (grads, rewards)
    }

    /// One stochastic rollout without gradients (the warm-up that re-estimates the normaliser).
    pub fn probe_rollout(&mut self) {
        self.collect_rollout(ActionSource::Sample);
        self.roll.advance();
        self.finished.clear();
    }
}

/// `log softmax(logits)[k]`.
fn log_prob(logits: &[f32], k: usize) -> f32 {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f32 = logits.iter().map(|l| expf::exp(l - max)).sum();
    logits[k] - max - sum.ln()
}

/// Samples an action from `Categorical(logits)`; returns it with its log-probability.
pub(crate) fn sample(logits: &[f32], rng: &mut FastRng) -> (usize, f32) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut probs = [0.0f32; 8];
    let mut sum = 0.0f32;
    for (p, l) in probs.iter_mut().zip(logits) {
        *p = expf::exp(l - max);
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

/// Env steps per second of one agent trained with `config` on the calling thread: one untimed
/// warm-up update, then updates until `min` has passed (at least two): `plan`'s calibration of
/// the trainer, the loop of [`crate::bench::bench_train`] shortened.
pub fn train_rate(config: PpoConfig, min: std::time::Duration) -> Result<f64, ConfigError> {
    let batch = config.batch();
    let mut trainer = Trainer::new(config)?;
    trainer.train_update();
    let start = std::time::Instant::now();
    let mut updates = 0usize;
    while updates < 2 || start.elapsed() < min {
        trainer.train_update();
        updates += 1;
    }
    Ok((updates * batch) as f64 / start.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::params::TrainParams;

    #[test]
    fn defaults_are_the_papers() {
        let c = PpoConfig::default();
        let p = c.params();
        assert_eq!(
            (p.envs, c.num_steps(), c.batch(), c.updates()),
            (100, 16, 1600, 1875)
        );
        assert_eq!(
            (p.lr, p.adam_eps, p.clip, p.epochs, p.minibatches),
            (7e-4, 1e-5, 0.2, 4, 10)
        );
        assert_eq!(
            (p.value_coef, p.entropy_coef, p.max_grad_norm, p.aux_coef),
            (0.5, 0.01, 0.5, 1.0)
        );
        assert!(!p.use_gae && p.clip_value_loss);
        let t32 = TrainParams {
            num_steps: Some(32),
            ..TrainParams::default()
        };
        assert_eq!(t32.to_config().unwrap().updates(), 937);
    }

    #[test]
    fn bad_parameters_are_rejected_before_work() {
        let d = TrainParams::default;
        let bad = [
            TrainParams { width: 0, ..d() },
            TrainParams {
                total_steps: 10,
                ..d()
            },
            TrainParams {
                minibatches: 7,
                ..d()
            },
            TrainParams { lr: -1.0, ..d() },
            TrainParams {
                aux: crate::aux_tasks::AuxTasks(vec![
                    AuxTask::DistanceReward,
                    AuxTask::ExploreBonus,
                ]),
                ..d()
            },
        ];
        let fields: Vec<&str> = bad
            .iter()
            .map(|p| p.to_config().unwrap_err().field)
            .collect();
        assert_eq!(
            fields,
            vec!["width", "total_steps", "minibatches", "lr", "aux"]
        );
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
