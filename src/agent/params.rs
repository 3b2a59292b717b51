//! The training parameters as a user writes them (pipeline `params:` of a `train` stage,
//! `mwm-pipe train --set key=value`), checked into a [`PpoConfig`].
//!
//! [`TrainParams`] is the one list of the names, types, docs and defaults (the paper's, §D.1,
//! §E.3): CleanRL's habit of every hyper-parameter in one struct. Its values are typed, so a bad
//! name is refused when the params are read, naming the parameter (and through it the file, line
//! and column), and each enum's names are spelled once, by its [`named!`](crate::named) list.
//! [`PpoConfig`] is a run: these values, checked and written canonically, plus only what they
//! resolve to (the layout, T); [`TrainParams::to_config`] is the one way to make one, so a
//! parameter is declared, documented and defaulted once, here. [`TrainParams::canonical`] writes
//! every equivalent spelling the same way (`4wall` → `4_wall_colors`, `batch_size` ↔ `num_steps`,
//! the variant's wall colours and poster made explicit), so equal runs get equal cache keys.

use super::model::HeadKind;
use super::{BackendKind, CategoricalLoss, NumericLoss};
use crate::aux_tasks::{AuxKind, AuxTask, AuxTasks};
use crate::maze::{Layout, Revision, Side, StartRule, Variant, WallColours};
use crate::params::{count, either, f32_decimal, f32_param, opt_count, ParamType};

// The loss settings' names, for `ALL` and messages; their serde form is derived where they are
// defined (the loss contract's file) from the same words, and a test below holds the two equal.
crate::named!(CategoricalLoss {
    DoubleSoftmax => "double_softmax",
    Standard => "standard",
});
crate::named!(NumericLoss {
    HalfMse => "half_mse",
    Mse => "mse",
});

/// The `poster` parameter: the wall the poster hangs on, or none (§A.3's other options). Its
/// names are the sides' and `none`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Poster(pub Option<Side>);

impl Poster {
    /// `none`, or the side's name.
    pub fn name(self) -> &'static str {
        self.0.map_or("none", Side::name)
    }
}

impl std::str::FromStr for Poster {
    type Err = String;
    /// `none`, or a side in any case (as [`Side`] reads it).
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "none" {
            return Ok(Poster(None));
        }
        s.parse::<Side>()
            .map(|side| Poster(Some(side)))
            .map_err(|_| {
                format!(
                    "`{s}` is not a poster: expected none, {}",
                    either(&Side::ALL.map(Side::name))
                )
            })
    }
}

impl ParamType for Poster {
    fn name() -> String {
        <String as ParamType>::name()
    }
}

crate::named!(@serde Poster);

crate::params_struct! {
    /// Every parameter of a training run; the defaults are the paper's (§D.1, §E.3).
    pub struct TrainParams {
        /// Maze variant: 4_wall_colors, 2_asymmetric_wall_colors, 2_symmetric_wall_colors,
        /// 1_wall_color, north_poster, east_poster or west_poster (or the reference names 4wall,
        /// pdistal, …).
        pub variant: Variant,
        /// Wall colours code of §A.3 (1, 2, 2.5, 3, 3.5 or 4); null = the variant's.
        pub wall_colors: Option<f64>,
        /// Poster: none, east, north, west or south; null = the variant's.
        pub poster: Option<Poster>,
        /// Auxiliary tasks: none, or `+`-joined names (goal_distance, angle_distance_e, faced_wall,
        /// quadrant_position, explore_bonus, …), or a reference config name (catfacewall, wall01, …).
        pub aux: AuxTasks,
        /// Start rule: code (what the runs did: uniform in [4, 296]², > 30 from the goal centre) or
        /// paper_text.
        pub start: StartRule,
        /// Environment code revision: training (the paper's runs) or ppo_aux (the later HEAD).
        pub revision: Revision,
        /// Trial index: seeds the network (seed) and env r (seed + r).
        #[serde(deserialize_with = "count")]
        pub seed: u32,
        /// Parallel environments.
        #[serde(deserialize_with = "count")]
        pub envs: usize,
        /// Steps per env per update T (batch = envs × T); null = 16, or batch_size / envs.
        #[serde(deserialize_with = "opt_count")]
        pub num_steps: Option<usize>,
        /// Batch per update (sets num_steps = batch_size / envs); null = envs × num_steps.
        #[serde(deserialize_with = "opt_count")]
        pub batch_size: Option<usize>,
        /// Environment steps of the run (updates = total_steps // num_steps // envs).
        #[serde(deserialize_with = "count")]
        pub total_steps: u64,
        /// Hidden width of the GRU and every MLP layer.
        #[serde(deserialize_with = "count")]
        pub width: usize,
        /// Implementation: native (hand-written Rust) or tch (libtorch autograd; computing with it
        /// needs a build with the `tch` feature).
        pub backend: BackendKind,
        /// Adam learning rate (constant).
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub lr: f32,
        /// Adam epsilon.
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub adam_eps: f32,
        /// Discount γ.
        pub gamma: f64,
        /// Generalised advantage estimation instead of n-step returns.
        pub use_gae: bool,
        /// GAE λ (used only with use_gae).
        pub gae_lambda: f64,
        /// PPO clip ε (policy ratio and value clipping).
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub clip: f32,
        /// PPO epochs per update.
        #[serde(deserialize_with = "count")]
        pub epochs: usize,
        /// Minibatches per epoch (whole env sequences; must divide envs).
        #[serde(deserialize_with = "count")]
        pub minibatches: usize,
        /// Value-loss coefficient.
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub value_coef: f32,
        /// Entropy coefficient.
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub entropy_coef: f32,
        /// Auxiliary-loss coefficient (the paper's "coef1" runs: 1).
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub aux_coef: f32,
        /// Global gradient-norm clip.
        #[serde(deserialize_with = "f32_param", serialize_with = "f32_decimal")]
        pub max_grad_norm: f32,
        /// Clipped value loss.
        pub clip_value_loss: bool,
        /// Categorical aux loss: double_softmax (cross-entropy on the softmax probabilities, as the
        /// code ran) or standard.
        pub categorical_loss: CategoricalLoss,
        /// Numeric aux loss: half_mse (½·MSE, as the code ran) or mse (the paper's text).
        pub numeric_loss: NumericLoss,
        /// Save a checkpoint after update j when j % checkpoint_interval == 0 (and after the last).
        #[serde(deserialize_with = "count")]
        pub checkpoint_interval: usize,
    }
}

/// A checked training run: its [`TrainParams`] (every parameter, documented there with the
/// paper's defaults), written canonically, and what they resolve to: the layout and `T`. Made only
/// by [`TrainParams::to_config`], which checks it, so its fields are read through methods and a
/// run is changed through its params; `Default` is the paper's run.
#[derive(Debug, Clone, PartialEq)]
pub struct PpoConfig {
    pub(super) params: TrainParams,
    /// Wall colours and poster: the variant's, unless `wall_colors` / `poster` override them
    /// (the other options of §A.3).
    pub(super) layout: Layout,
    /// Steps per env per update `T` (batch = envs × T): `num_steps`, or `batch_size / envs`.
    pub(super) num_steps: usize,
}

/// A configuration that cannot train.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid training parameter `{field}`: {message}")]
pub struct ConfigError {
    pub field: &'static str,
    pub message: String,
}

/// The largest hidden width that trains (the paper's are 16 and 64); its orthogonal
/// initialisation alone is a QR of a 3·width × width matrix.
pub const MAX_WIDTH: usize = 1024;
/// The most parallel environments.
pub const MAX_ENVS: usize = 10_000;
/// The most steps per env per update.
pub const MAX_NUM_STEPS: usize = 100_000;
/// The largest batch (envs × num_steps) per update; the paper's are 1,600 and 3,200.
pub const MAX_BATCH: usize = 1_000_000;
/// The most PPO epochs per update.
pub const MAX_EPOCHS: usize = 1_000;
/// The longest run in env steps (the paper's: 3,000,000).
pub const MAX_TOTAL_STEPS: u64 = 10_000_000_000;

impl PpoConfig {
    /// The run's parameters, every value explicit (the layout, T and the batch included).
    pub fn params(&self) -> &TrainParams {
        &self.params
    }

    /// Wall colours and poster of the run's maze.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Steps per env per update `T`.
    pub fn num_steps(&self) -> usize {
        self.num_steps
    }

    /// Auxiliary tasks of the condition (empty = control).
    pub fn aux_tasks(&self) -> &[AuxTask] {
        &self.params.aux.0
    }

    /// Batch size per update.
    pub fn batch(&self) -> usize {
        self.params.envs * self.num_steps
    }

    /// Number of updates: `total_steps // T // envs`, as the reference computes it.
    pub fn updates(&self) -> usize {
        (self.params.total_steps / self.num_steps as u64 / self.params.envs as u64) as usize
    }

    /// Checks every parameter before any work starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, message: String| Err(ConfigError { field, message });
        if self.params.envs == 0 {
            return err("envs", "must be at least 1".into());
        }
        if self.num_steps == 0 {
            return err("num_steps", "must be at least 1".into());
        }
        if self.params.width == 0 {
            return err("width", "must be at least 1".into());
        }
        // In this order, each checked only once the ones before it hold (the batch's product
        // cannot overflow once envs and num_steps are bounded).
        /// A bounded param: its name, its value in a run, the most it may be, what it counts.
        type Bound = (&'static str, fn(&PpoConfig) -> u64, u64, &'static str);
        let bounds: [Bound; 6] = [
            (
                "width",
                |c| c.params.width as u64,
                MAX_WIDTH as u64,
                "hidden units",
            ),
            (
                "envs",
                |c| c.params.envs as u64,
                MAX_ENVS as u64,
                "environments",
            ),
            (
                "num_steps",
                |c| c.num_steps as u64,
                MAX_NUM_STEPS as u64,
                "steps per env per update",
            ),
            (
                "batch_size",
                |c| (c.params.envs * c.num_steps) as u64,
                MAX_BATCH as u64,
                "samples per update (envs × num_steps)",
            ),
            (
                "epochs",
                |c| c.params.epochs as u64,
                MAX_EPOCHS as u64,
                "epochs",
            ),
            (
                "total_steps",
                |c| c.params.total_steps,
                MAX_TOTAL_STEPS,
                "env steps",
            ),
        ];
        for (field, value, max, what) in bounds {
            let v = value(self);
            if v > max {
                return err(
                    field,
                    format!("{v} is more than {max}, the most {what} a run may have"),
                );
            }
        }
        if self.params.minibatches == 0 || self.params.envs % self.params.minibatches != 0 {
            return err(
                "minibatches",
                format!(
                    "{} must divide the number of envs ({}) into equal groups",
                    self.params.minibatches, self.params.envs
                ),
            );
        }
        if self.params.epochs == 0 {
            return err("epochs", "must be at least 1".into());
        }
        if self.updates() == 0 {
            return err(
                "total_steps",
                format!(
                    "{} is less than one batch ({} envs × {} steps)",
                    self.params.total_steps, self.params.envs, self.num_steps
                ),
            );
        }
        if self.params.checkpoint_interval == 0 {
            return err("checkpoint_interval", "must be at least 1".into());
        }
        for (field, v) in [
            ("lr", self.params.lr),
            ("adam_eps", self.params.adam_eps),
            ("clip", self.params.clip),
            ("max_grad_norm", self.params.max_grad_norm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(field, format!("{v} must be a positive number"));
            }
        }
        for (field, v) in [
            ("value_coef", self.params.value_coef),
            ("entropy_coef", self.params.entropy_coef),
            ("aux_coef", self.params.aux_coef),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(field, format!("{v} must be a non-negative number"));
            }
        }
        if !(self.params.gamma > 0.0 && self.params.gamma <= 1.0) {
            return err("gamma", format!("{} must lie in (0, 1]", self.params.gamma));
        }
        if !(0.0..=1.0).contains(&self.params.gae_lambda) {
            return err(
                "gae_lambda",
                format!("{} must lie in [0, 1]", self.params.gae_lambda),
            );
        }
        let is_reward = |t: &&AuxTask| t.kind() == AuxKind::Reward;
        if self.aux_tasks().iter().filter(is_reward).count() > 1 {
            let names: Vec<&str> = AuxTask::ALL
                .iter()
                .filter(is_reward)
                .map(|t| t.name())
                .collect();
            return err(
                "aux",
                format!(
                    "at most one reward task ({}) per run",
                    crate::params::either(&names)
                ),
            );
        }
        Ok(())
    }
}

/// T when neither `num_steps` nor `batch_size` is given: the paper's (a batch of 1,600 over its
/// 100 envs).
const DEFAULT_NUM_STEPS: usize = 16;

impl Default for TrainParams {
    /// The paper's run (§D.1, §E.3); unset: the layout (the variant's) and T and the batch (each
    /// from the other, else [`DEFAULT_NUM_STEPS`]).
    fn default() -> Self {
        TrainParams {
            variant: Variant::NorthPoster,
            wall_colors: None,
            poster: None,
            aux: AuxTasks::default(),
            start: StartRule::Code,
            revision: Revision::Training,
            seed: 0,
            envs: 100,
            num_steps: None,
            batch_size: None,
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

impl Default for PpoConfig {
    /// The paper's run: [`TrainParams::default`] with its variant's layout.
    fn default() -> Self {
        let p = TrainParams::default();
        p.run(p.variant.layout(), DEFAULT_NUM_STEPS)
    }
}

impl TrainParams {
    /// Every parameter of `c`, written canonically: the layout, T and the batch explicit.
    pub fn from_config(c: &PpoConfig) -> TrainParams {
        c.params.clone()
    }

    /// The run of these values on `layout` with `num_steps` steps per env per update, its params
    /// written with both made explicit.
    fn run(&self, layout: Layout, num_steps: usize) -> PpoConfig {
        let params = TrainParams {
            wall_colors: Some(layout.walls.code()),
            poster: Some(Poster(layout.poster)),
            num_steps: Some(num_steps),
            batch_size: Some(self.envs.saturating_mul(num_steps)),
            ..self.clone()
        };
        PpoConfig {
            params,
            layout,
            num_steps,
        }
    }
}

impl TrainParams {
    /// The run these parameters describe, checked before any work.
    pub fn to_config(&self) -> Result<PpoConfig, ConfigError> {
        let config = self.run(self.layout()?, self.steps_per_update()?);
        config.validate()?;
        Ok(config)
    }

    /// The variant's wall colours and poster, unless `wall_colors` / `poster` override them.
    fn layout(&self) -> Result<Layout, ConfigError> {
        let mut layout = self.variant.layout();
        if let Some(code) = self.wall_colors {
            layout.walls = WallColours::ALL
                .into_iter()
                .find(|w| w.code() == code)
                .ok_or_else(|| {
                    let codes: Vec<String> = WallColours::ALL
                        .iter()
                        .map(|w| w.code().to_string())
                        .collect();
                    let codes: Vec<&str> = codes.iter().map(String::as_str).collect();
                    ConfigError {
                        field: "wall_colors",
                        message: format!("`{code}` is not a wall_colors code ({})", either(&codes)),
                    }
                })?;
        }
        if let Some(Poster(side)) = self.poster {
            layout.poster = side;
        }
        Ok(layout)
    }

    /// T: `num_steps`, or `batch_size / envs`, or [`DEFAULT_NUM_STEPS`]; given both, they must
    /// agree.
    fn steps_per_update(&self) -> Result<usize, ConfigError> {
        let envs = self.envs;
        let bad = |message: String| ConfigError {
            field: "batch_size",
            message,
        };
        match (self.num_steps, self.batch_size) {
            (t, None) => Ok(t.unwrap_or(DEFAULT_NUM_STEPS)),
            // No envs: `validate` says so.
            (t, Some(_)) if envs == 0 => Ok(t.unwrap_or(DEFAULT_NUM_STEPS)),
            (Some(t), Some(b)) if b > 0 && b % envs == 0 && t.checked_mul(envs) != Some(b) => Err(
                bad(format!("{b} disagrees with num_steps {t} × envs {envs}")),
            ),
            (_, Some(b)) if b > 0 && b % envs == 0 => Ok(b / envs),
            (_, Some(b)) => Err(bad(format!(
                "{b} is not a positive multiple of envs ({envs})"
            ))),
        }
    }

    /// Checked and written canonically (equal runs ⇒ equal values): every value explicit, and the
    /// ones the run does not use (λ without GAE, aux settings without such heads) at their defaults.
    pub fn canonical(&self) -> Result<TrainParams, ConfigError> {
        let config = self.to_config()?;
        let mut p = TrainParams::from_config(&config);
        let d = TrainParams::default();
        let heads = config.model_spec().aux_heads;
        if !config.params.use_gae {
            p.gae_lambda = d.gae_lambda;
        }
        if heads.is_empty() {
            p.aux_coef = d.aux_coef;
        }
        if !heads
            .iter()
            .any(|h| matches!(h.kind, HeadKind::Categorical(_)))
        {
            p.categorical_loss = d.categorical_loss;
        }
        if !heads.iter().any(|h| h.kind == HeadKind::Numeric) {
            p.numeric_loss = d.numeric_loss;
        }
        Ok(p)
    }

    /// Parses `key=value` pairs (`--set`) over the defaults.
    pub fn from_pairs(
        pairs: &[(String, String)],
    ) -> Result<TrainParams, crate::params::ParamError> {
        crate::params::from_object(crate::params::object_from_pairs(pairs))
    }

    /// Every parameter as `(name, JSON text)`, for table metadata.
    pub fn to_pairs(&self) -> Vec<(String, String)> {
        let value = serde_json::to_value(self).unwrap_or_default();
        value
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| {
                        let text = v.as_str().map_or_else(|| v.to_string(), str::to_string);
                        (k.clone(), text)
                    })
                    .collect()
            })
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aux_tasks::AuxTask;
    use crate::params::Documented;

    fn pairs(p: &[(&str, &str)]) -> Vec<(String, String)> {
        p.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn defaults_are_the_papers_and_every_field_is_documented() {
        let c = TrainParams::default().to_config().unwrap();
        assert_eq!(c, PpoConfig::default());
        let docs = TrainParams::docs();
        assert_eq!(docs.len(), 29);
        assert!(docs.iter().all(|d| !d.doc.is_empty()), "{docs:?}");
        let lr = docs.iter().find(|d| d.name == "lr").unwrap();
        assert_eq!((lr.ty.as_str(), lr.default.as_str()), ("number", "0.0007"));
    }

    #[test]
    fn equivalent_spellings_are_one_canonical_form() {
        let a = TrainParams::from_pairs(&pairs(&[
            ("total_steps", "3e6"),
            ("variant", "4wall"),
            ("batch_size", "3200"),
        ]))
        .unwrap();
        let b = TrainParams::from_pairs(&pairs(&[
            ("total_steps", "3_000_000"),
            ("variant", "4_wall_colors"),
            ("num_steps", "32"),
        ]))
        .unwrap();
        assert_ne!(a, b);
        assert_eq!(a.canonical().unwrap(), b.canonical().unwrap());
        let c = a.canonical().unwrap();
        assert_eq!(c.canonical().unwrap(), c, "canonical is a fixed point");
        assert_eq!(
            (c.num_steps, c.batch_size, c.wall_colors),
            (Some(32), Some(3200), Some(4.0))
        );
        let e = TrainParams::from_pairs(&pairs(&[("num_steps", "16"), ("batch_size", "3200")]))
            .unwrap()
            .to_config()
            .unwrap_err();
        assert_eq!(e.field, "batch_size", "{e}");
        // Values the run does not use do not split the key.
        let canon = |p: &[(&str, &str)]| {
            TrainParams::from_pairs(&pairs(p))
                .unwrap()
                .canonical()
                .unwrap()
        };
        assert_eq!(
            canon(&[("gae_lambda", "0.9")]),
            canon(&[("gae_lambda", "0.5")])
        );
        assert_ne!(
            canon(&[("gae_lambda", "0.9"), ("use_gae", "true")]),
            canon(&[("gae_lambda", "0.5"), ("use_gae", "true")])
        );
        assert_eq!(
            canon(&[("numeric_loss", "mse")]),
            canon(&[]),
            "control has no numeric head"
        );
        assert_ne!(
            canon(&[("numeric_loss", "mse"), ("aux", "goal_distance")]),
            canon(&[("aux", "goal_distance")])
        );
    }

    #[test]
    fn bad_values_name_their_parameter() {
        let e = TrainParams::from_pairs(&pairs(&[("learning_rate", "1")])).unwrap_err();
        assert_eq!(e.param, "learning_rate");
        assert!(e.hint.unwrap().contains("lr"));
        let e = TrainParams::from_pairs(&pairs(&[("total_steps", "-5")])).unwrap_err();
        assert_eq!(e.param, "total_steps");
        let e = TrainParams::from_pairs(&pairs(&[("lr", "fast")])).unwrap_err();
        assert_eq!(e.param, "lr");
        for (param, value) in [
            ("aux", "faced_wal"),
            ("variant", "south_poster"),
            ("poster", "up"),
            ("start", "anywhere"),
            ("revision", "head"),
            ("backend", "cuda"),
            ("categorical_loss", "focal"),
            ("numeric_loss", "l1"),
            ("lr", "1e300"),
            ("entropy_coef", "1e-300"),
        ] {
            let e = TrainParams::from_pairs(&pairs(&[(param, value)])).unwrap_err();
            assert_eq!(e.param, param, "{e:?}");
            assert!(e.message.contains(value), "{param}: {}", e.message);
        }
        let e = TrainParams::from_pairs(&pairs(&[("revision", "head")])).unwrap_err();
        assert_eq!(
            e.message,
            "`head` is not a code revision: expected training or ppo_aux"
        );
        let e = TrainParams::from_pairs(&pairs(&[("lr", "1e300")])).unwrap_err();
        assert!(
            e.message.contains("beyond the range of a 32-bit float"),
            "{e:?}"
        );
        let p = TrainParams::from_pairs(&pairs(&[("batch_size", "150")])).unwrap();
        assert_eq!(p.to_config().unwrap_err().field, "batch_size");
        let p = TrainParams::from_pairs(&pairs(&[("wall_colors", "5")])).unwrap();
        assert_eq!(p.to_config().unwrap_err().field, "wall_colors");
    }

    /// A value's serde form as text (empty when it is not a string).
    fn json<T: serde::Serialize>(v: &T) -> String {
        serde_json::to_value(v)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }

    #[test]
    fn every_enum_value_is_written_as_its_name() {
        for v in CategoricalLoss::ALL {
            assert_eq!(json(&v), v.name());
        }
        for v in NumericLoss::ALL {
            assert_eq!(json(&v), v.name());
        }
        for v in Variant::ALL {
            assert_eq!(json(&v), v.name());
            assert_eq!(v.code_name().parse::<Variant>(), Ok(v));
        }
        for v in BackendKind::ALL {
            assert_eq!(json(&v), v.name());
        }
        for v in Revision::ALL {
            assert_eq!(json(&v), v.name());
        }
        for v in StartRule::ALL {
            assert_eq!(json(&v), v.name());
        }
        assert_eq!(json(&Poster(None)), "none");
        assert_eq!("North".parse::<Poster>(), Ok(Poster(Some(Side::North))));
    }

    #[test]
    fn each_named_fields_doc_lists_its_names() {
        let docs = TrainParams::docs();
        let check = |field: &str, names: &[&str]| {
            let doc = docs
                .iter()
                .find(|d| d.name == field)
                .map(|d| d.doc.as_str());
            for n in names {
                assert!(
                    doc.unwrap_or_default().contains(n),
                    "{field}'s doc lacks {n}"
                );
            }
        };
        check("variant", &Variant::ALL.map(Variant::name)[..]);
        check("poster", &Side::ALL.map(Side::name)[..]);
        check("start", &StartRule::ALL.map(StartRule::name)[..]);
        check("revision", &Revision::ALL.map(Revision::name)[..]);
        check("backend", &BackendKind::ALL.map(BackendKind::name)[..]);
        check(
            "categorical_loss",
            &CategoricalLoss::ALL.map(CategoricalLoss::name)[..],
        );
        check("numeric_loss", &NumericLoss::ALL.map(NumericLoss::name)[..]);
    }

    #[test]
    fn the_canonical_form_is_the_stored_studys() {
        // The params of a stored train entry of the paper's study (/work/store, written before
        // the params were typed): cache keys hash this form, so it must not change.
        let p = TrainParams::from_pairs(&pairs(&[("variant", "4wall"), ("seed", "8")]))
            .unwrap()
            .canonical()
            .unwrap();
        let stored = serde_json::json!({
            "adam_eps": 0.00001,
            "aux": "none",
            "aux_coef": 1.0,
            "backend": "native",
            "batch_size": 1600,
            "categorical_loss": "double_softmax",
            "checkpoint_interval": 10,
            "clip": 0.2,
            "clip_value_loss": true,
            "entropy_coef": 0.01,
            "envs": 100,
            "epochs": 4,
            "gae_lambda": 0.95,
            "gamma": 0.99,
            "lr": 0.0007,
            "max_grad_norm": 0.5,
            "minibatches": 10,
            "num_steps": 16,
            "numeric_loss": "half_mse",
            "poster": "none",
            "revision": "training",
            "seed": 8,
            "start": "code",
            "total_steps": 3000000,
            "use_gae": false,
            "value_coef": 0.5,
            "variant": "4_wall_colors",
            "wall_colors": 4.0,
            "width": 16
        });
        assert_eq!(serde_json::to_value(&p).unwrap(), stored);
    }

    #[test]
    fn layout_overrides_and_conditions_survive_the_canonical_form() {
        let p = TrainParams::from_pairs(&pairs(&[
            ("variant", "1_wall_color"),
            ("wall_colors", "3.5"),
            ("poster", "south"),
            ("aux", "catfacequad"),
        ]))
        .unwrap();
        let c = p.canonical().unwrap().to_config().unwrap();
        assert_eq!(c.layout.walls, WallColours::ThreeAsymmetric);
        assert_eq!(c.layout.poster, Some(Side::South));
        assert_eq!(
            c.aux_tasks(),
            [AuxTask::FacedWall, AuxTask::QuadrantPosition]
        );
    }
}
