//! The training parameters as a user writes them (pipeline `params:` of a `train` stage,
//! `mwm-pipe train --set key=value`), checked into a [`PpoConfig`].
//!
//! [`TrainParams`] is the one list of the names, types, docs and (through `PpoConfig::default()`)
//! defaults. [`TrainParams::canonical`] writes every equivalent spelling the same way (`4wall` →
//! `4_wall_colors`, `batch_size` ↔ `num_steps`, the variant's wall colours and poster made explicit),
//! so equal runs get equal cache keys.

use super::model::HeadKind;
use super::native::{CategoricalLoss, NumericLoss};
use super::ppo::{ConfigError, PpoConfig};
use super::BackendKind;
use crate::maze::{Revision, Side, StartRule, Variant, WallColours};
use crate::params::{count, opt_count};

crate::params_struct! {
    /// Every parameter of a training run; the defaults are the paper's (§D.1, §E.3).
    pub struct TrainParams {
        /// Maze variant: 4_wall_colors, 2_asymmetric_wall_colors, 2_symmetric_wall_colors,
        /// 1_wall_color, north_poster, east_poster or west_poster (or the reference names 4wall,
        /// pdistal, …).
        pub variant: String,
        /// Wall colours code of §A.3 (1, 2, 2.5, 3, 3.5 or 4); null = the variant's.
        pub wall_colors: Option<f64>,
        /// Poster: none, east, north, west or south; null = the variant's.
        pub poster: Option<String>,
        /// Auxiliary tasks: none, or `+`-joined names (goal_distance, angle_distance_e, faced_wall,
        /// quadrant_position, explore_bonus, …), or a reference config name (catfacewall, wall01, …).
        pub aux: String,
        /// Start rule: code (what the runs did: uniform in [4, 296]², > 30 from the goal centre) or
        /// paper_text.
        pub start: String,
        /// Environment code revision: training (the paper's runs) or ppo_aux (the later HEAD).
        pub revision: String,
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
        pub backend: String,
        /// Adam learning rate (constant).
        pub lr: f64,
        /// Adam epsilon.
        pub adam_eps: f64,
        /// Discount γ.
        pub gamma: f64,
        /// Generalised advantage estimation instead of n-step returns.
        pub use_gae: bool,
        /// GAE λ (used only with use_gae).
        pub gae_lambda: f64,
        /// PPO clip ε (policy ratio and value clipping).
        pub clip: f64,
        /// PPO epochs per update.
        #[serde(deserialize_with = "count")]
        pub epochs: usize,
        /// Minibatches per epoch (whole env sequences; must divide envs).
        #[serde(deserialize_with = "count")]
        pub minibatches: usize,
        /// Value-loss coefficient.
        pub value_coef: f64,
        /// Entropy coefficient.
        pub entropy_coef: f64,
        /// Auxiliary-loss coefficient (the paper's "coef1" runs: 1).
        pub aux_coef: f64,
        /// Global gradient-norm clip.
        pub max_grad_norm: f64,
        /// Clipped value loss.
        pub clip_value_loss: bool,
        /// Categorical aux loss: double_softmax (cross-entropy on the softmax probabilities, as the
        /// code ran) or standard.
        pub categorical_loss: String,
        /// Numeric aux loss: half_mse (½·MSE, as the code ran) or mse (the paper's text).
        pub numeric_loss: String,
        /// Save a checkpoint after update j when j % checkpoint_interval == 0 (and after the last).
        #[serde(deserialize_with = "count")]
        pub checkpoint_interval: usize,
    }
}

impl Default for TrainParams {
    fn default() -> Self {
        let mut p = TrainParams::from_config(&PpoConfig::default());
        // Unset: the variant's layout, and T and the batch from each other.
        p.wall_colors = None;
        p.poster = None;
        p.num_steps = None;
        p.batch_size = None;
        p
    }
}

/// An f32 as the f64 with the same shortest decimal (7e-4, not 0.000699999975…), so canonical
/// params read as they were written.
fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

fn bad(field: &'static str, value: &str, what: &str) -> ConfigError {
    ConfigError {
        field,
        message: format!("`{value}` is not {what}"),
    }
}

impl TrainParams {
    /// Every parameter of `c`, written canonically.
    pub fn from_config(c: &PpoConfig) -> TrainParams {
        let name = |s: &str| s.to_string();
        TrainParams {
            variant: c.variant.name().into(),
            wall_colors: Some(c.layout.walls.code()),
            poster: Some(c.layout.poster.map_or("none", Side::name).into()),
            aux: if c.aux_tasks.is_empty() {
                "none".into()
            } else {
                c.aux_tasks
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>()
                    .join("+")
            },
            start: name(match c.start {
                StartRule::Code => "code",
                StartRule::PaperText => "paper_text",
            }),
            revision: name(match c.revision {
                Revision::Training => "training",
                Revision::PpoAux => "ppo_aux",
            }),
            seed: c.seed,
            envs: c.envs,
            num_steps: Some(c.num_steps),
            batch_size: Some(c.batch()),
            total_steps: c.total_steps,
            width: c.width,
            backend: name(match c.backend {
                BackendKind::Native => "native",
                BackendKind::Tch => "tch",
            }),
            lr: decimal(c.lr),
            adam_eps: decimal(c.adam_eps),
            gamma: c.gamma,
            use_gae: c.use_gae,
            gae_lambda: c.gae_lambda,
            clip: decimal(c.clip),
            epochs: c.epochs,
            minibatches: c.minibatches,
            value_coef: decimal(c.value_coef),
            entropy_coef: decimal(c.entropy_coef),
            aux_coef: decimal(c.aux_coef),
            max_grad_norm: decimal(c.max_grad_norm),
            clip_value_loss: c.clip_value_loss,
            categorical_loss: name(match c.categorical_loss {
                CategoricalLoss::DoubleSoftmax => "double_softmax",
                CategoricalLoss::Standard => "standard",
            }),
            numeric_loss: name(match c.numeric_loss {
                NumericLoss::HalfMse => "half_mse",
                NumericLoss::Mse => "mse",
            }),
            checkpoint_interval: c.checkpoint_interval,
        }
    }

    /// The run these parameters describe, checked before any work.
    pub fn to_config(&self) -> Result<PpoConfig, ConfigError> {
        let TrainParams {
            variant,
            wall_colors,
            poster,
            aux,
            start,
            revision,
            seed,
            envs,
            num_steps,
            batch_size,
            total_steps,
            width,
            backend,
            lr,
            adam_eps,
            gamma,
            use_gae,
            gae_lambda,
            clip,
            epochs,
            minibatches,
            value_coef,
            entropy_coef,
            aux_coef,
            max_grad_norm,
            clip_value_loss,
            categorical_loss,
            numeric_loss,
            checkpoint_interval,
        } = self;
        let variant: Variant =
            variant
                .parse()
                .map_err(|e: crate::maze::arena::UnknownVariant| ConfigError {
                    field: "variant",
                    message: e.to_string(),
                })?;
        let mut layout = variant.layout();
        if let Some(code) = wall_colors {
            layout.walls = WallColours::ALL
                .into_iter()
                .find(|w| w.code() == *code)
                .ok_or_else(|| {
                    bad(
                        "wall_colors",
                        &code.to_string(),
                        "a wall_colors code (1, 2, 2.5, 3, 3.5 or 4)",
                    )
                })?;
        }
        if let Some(p) = poster {
            layout.poster = match p.as_str() {
                "none" => None,
                side => Some(
                    side.parse()
                        .map_err(|_| bad("poster", side, "none, east, north, west or south"))?,
                ),
            };
        }
        // These train as 32-bit floats: a value beyond that range is named as written, not as
        // the `inf` (or 0) it would become.
        for (field, v) in [
            ("lr", *lr),
            ("adam_eps", *adam_eps),
            ("clip", *clip),
            ("value_coef", *value_coef),
            ("entropy_coef", *entropy_coef),
            ("aux_coef", *aux_coef),
            ("max_grad_norm", *max_grad_norm),
        ] {
            if v.is_finite() && v.abs() > f64::from(f32::MAX) {
                return Err(ConfigError {
                    field,
                    message: format!(
                        "{v:e} is beyond the range of a 32-bit float (±3.4e38), which it trains as"
                    ),
                });
            }
            if v != 0.0 && (v as f32) == 0.0 {
                return Err(ConfigError {
                    field,
                    message: format!(
                        "{v:e} is too small for a 32-bit float (the smallest is ≈1.4e-45), which \
                         it trains as: it would be 0"
                    ),
                });
            }
        }
        let default_steps = PpoConfig::default().num_steps;
        let num_steps = match (*num_steps, *batch_size) {
            (t, None) => t.unwrap_or(default_steps),
            // No envs: `validate` says so.
            (t, Some(_)) if *envs == 0 => t.unwrap_or(default_steps),
            (t, Some(b)) if b > 0 && b % envs == 0 => match t {
                Some(t) if t * envs != b => {
                    return Err(ConfigError {
                        field: "batch_size",
                        message: format!("{b} disagrees with num_steps {t} × envs {envs}"),
                    })
                }
                _ => b / envs,
            },
            (_, Some(b)) => {
                return Err(ConfigError {
                    field: "batch_size",
                    message: format!("{b} is not a positive multiple of envs ({envs})"),
                })
            }
        };
        let config = PpoConfig {
            variant,
            layout,
            aux_tasks: crate::aux_tasks::parse_condition(aux).map_err(|e| ConfigError {
                field: "aux",
                message: e.to_string(),
            })?,
            start: match start.as_str() {
                "code" => StartRule::Code,
                "paper_text" => StartRule::PaperText,
                v => return Err(bad("start", v, "a start rule (code or paper_text)")),
            },
            revision: match revision.as_str() {
                "training" => Revision::Training,
                "ppo_aux" => Revision::PpoAux,
                v => return Err(bad("revision", v, "a code revision (training or ppo_aux)")),
            },
            seed: *seed,
            envs: *envs,
            num_steps,
            total_steps: *total_steps,
            width: *width,
            backend: backend.parse().map_err(|e: String| ConfigError {
                field: "backend",
                message: e,
            })?,
            lr: *lr as f32,
            adam_eps: *adam_eps as f32,
            gamma: *gamma,
            use_gae: *use_gae,
            gae_lambda: *gae_lambda,
            clip: *clip as f32,
            epochs: *epochs,
            minibatches: *minibatches,
            value_coef: *value_coef as f32,
            entropy_coef: *entropy_coef as f32,
            aux_coef: *aux_coef as f32,
            max_grad_norm: *max_grad_norm as f32,
            clip_value_loss: *clip_value_loss,
            categorical_loss: match categorical_loss.as_str() {
                "double_softmax" => CategoricalLoss::DoubleSoftmax,
                "standard" => CategoricalLoss::Standard,
                v => return Err(bad("categorical_loss", v, "double_softmax or standard")),
            },
            numeric_loss: match numeric_loss.as_str() {
                "half_mse" => NumericLoss::HalfMse,
                "mse" => NumericLoss::Mse,
                v => return Err(bad("numeric_loss", v, "half_mse or mse")),
            },
            checkpoint_interval: *checkpoint_interval,
        };
        config.validate()?;
        Ok(config)
    }

    /// Checked and written canonically (equal runs ⇒ equal values): every value explicit, and the
    /// ones the run does not use (λ without GAE, aux settings without such heads) at their defaults.
    pub fn canonical(&self) -> Result<TrainParams, ConfigError> {
        let config = self.to_config()?;
        let mut p = TrainParams::from_config(&config);
        let d = TrainParams::from_config(&PpoConfig::default());
        let heads = config.model_spec().aux_heads;
        if !config.use_gae {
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
        let p = TrainParams::from_pairs(&pairs(&[("aux", "faced_wal")])).unwrap();
        assert_eq!(p.to_config().unwrap_err().field, "aux");
        let p = TrainParams::from_pairs(&pairs(&[("batch_size", "150")])).unwrap();
        assert_eq!(p.to_config().unwrap_err().field, "batch_size");
        let p = TrainParams::from_pairs(&pairs(&[("wall_colors", "5")])).unwrap();
        assert_eq!(p.to_config().unwrap_err().field, "wall_colors");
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
            c.aux_tasks,
            vec![AuxTask::FacedWall, AuxTask::QuadrantPosition]
        );
    }
}
