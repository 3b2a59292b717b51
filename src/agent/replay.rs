//! Replays PPO updates and rollout collections recorded from the reference training code
//! (format: tests/fixtures/golden-update/README.md) through this project's implementation.
//!
//! The backends are tested against libtorch, which shares this project's reading of the spec; these
//! replays test the reading itself against what the original code computed, tensor by tensor:
//! - an update: weights and Adam state before, the normalised rollout storage and the minibatch
//!   permutations → weights, Adam moments and logged losses after (plus returns and the rollout's own
//!   values, log-probs and hidden states recomputed from the weights before);
//! - a rollout collection: envs seeded as recorded, the recorded weights and actions → normalised
//!   observations, rewards, masks, values, log-probs and hidden states.

use super::loss::{CategoricalLoss, LossConfig, LossWeights, NumericLoss};
use super::model::{AuxHead, HeadKind, ModelSpec, ParamLayout};
use super::optim::Adam;
use super::params::{Poster, PpoConfig, TrainParams};
use super::ppo::{ppo_epochs, Scratch, Storage, Trainer, UpdateSettings};
use super::{Backend, BackendKind, TchUnavailable};
use crate::aux_tasks::{AuxTask, AuxTasks};
use crate::maze::{Revision, Side, WallColours};
use serde_json::Value;

/// Weights must land within this of the reference's after an update (README: a float64 replay of the
/// reference lands within 6.4e-7 of its float32 result, so a correct float32 implementation with
/// another summation order is within about 1e-6).
pub const TOLERANCE: f64 = 1e-5;

/// A recorded file that cannot be replayed, naming the JSON field (or `backend`: one this build
/// cannot compute with).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}`: {message}")]
pub struct ReplayError {
    pub field: String,
    pub message: String,
}

fn err<T>(field: impl Into<String>, message: impl Into<String>) -> Result<T, ReplayError> {
    Err(ReplayError {
        field: field.into(),
        message: message.into(),
    })
}

fn unavailable(e: TchUnavailable) -> ReplayError {
    ReplayError {
        field: "backend".into(),
        message: e.to_string(),
    }
}

/// `{"shape": [...], "dtype": ..., "values": [...]}`, values row-major.
struct Tensor {
    shape: Vec<usize>,
    values: Vec<f64>,
}

fn field<'a>(v: &'a Value, key: &str, path: &str) -> Result<&'a Value, ReplayError> {
    v.get(key).ok_or_else(|| ReplayError {
        field: if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        },
        message: "missing".into(),
    })
}

fn tensor(v: &Value, path: &str) -> Result<Tensor, ReplayError> {
    let shape = field(v, "shape", path)?
        .as_array()
        .and_then(|a| {
            a.iter()
                .map(|d| d.as_u64().and_then(|d| usize::try_from(d).ok()))
                .collect::<Option<Vec<usize>>>()
        })
        .ok_or_else(|| ReplayError {
            field: format!("{path}.shape"),
            message: "not a list of sizes".into(),
        })?;
    let values = field(v, "values", path)?
        .as_array()
        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
        .ok_or_else(|| ReplayError {
            field: format!("{path}.values"),
            message: "not a list of numbers".into(),
        })?;
    let size = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| ReplayError {
            field: format!("{path}.shape"),
            message: format!("{shape:?} overflows"),
        })?;
    if values.len() != size {
        return err(
            format!("{path}.values"),
            format!("{} values for shape {shape:?}", values.len()),
        );
    }
    Ok(Tensor { shape, values })
}

fn tensor_of_shape(
    v: &Value,
    key: &str,
    path: &str,
    shape: &[usize],
) -> Result<Vec<f64>, ReplayError> {
    let t = tensor(field(v, key, path)?, &format!("{path}.{key}"))?;
    if t.shape != shape {
        return err(
            format!("{path}.{key}"),
            format!("shape {:?}, expected {shape:?}", t.shape),
        );
    }
    Ok(t.values)
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn max_abs_diff(a: impl IntoIterator<Item = f64>, b: impl IntoIterator<Item = f64>) -> f64 {
    a.into_iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The reference's parameter names ↔ this project's layout, with the model they imply.
struct NameMap {
    spec: ModelSpec,
    layout: ParamLayout,
    /// (reference name, layout name) for every tensor.
    pairs: Vec<(String, String)>,
}

/// The fixed part of the reference's state_dict names.
const TRUNK: [(&str, &str); 16] = [
    ("base.gru.weight_ih_l0", "gru.weight_ih"),
    ("base.gru.weight_hh_l0", "gru.weight_hh"),
    ("base.gru.bias_ih_l0", "gru.bias_ih"),
    ("base.gru.bias_hh_l0", "gru.bias_hh"),
    ("base.critic0.0.weight", "critic0.weight"),
    ("base.critic0.0.bias", "critic0.bias"),
    ("base.actor0.0.weight", "actor0.weight"),
    ("base.actor0.0.bias", "actor0.bias"),
    ("base.critic1.0.weight", "critic1.weight"),
    ("base.critic1.0.bias", "critic1.bias"),
    ("base.actor1.0.weight", "actor1.weight"),
    ("base.actor1.0.bias", "actor1.bias"),
    ("base.critic_head.weight", "critic_head.weight"),
    ("base.critic_head.bias", "critic_head.bias"),
    ("dist.linear.weight", "policy.weight"),
    ("dist.linear.bias", "policy.bias"),
];

/// Sort key that orders `auxiliary10` after `auxiliary9`.
fn natural_key(s: &str) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut text = String::new();
    let mut digits = String::new();
    for c in s.chars() {
        if c.is_ascii_digit() {
            digits.push(c);
        } else {
            if !digits.is_empty() {
                out.push((
                    std::mem::take(&mut text),
                    digits.parse().unwrap_or(u64::MAX),
                ));
                digits.clear();
            }
            text.push(c);
        }
    }
    out.push((text, digits.parse().unwrap_or(0)));
    out
}

impl NameMap {
    /// Reads the model from a state_dict: width from the GRU, auxiliary heads from the tensors that
    /// are not part of the trunk (grouped by prefix, in natural order). A head is what the
    /// reference's module is: a plain `Linear` (`base.auxiliaryK.weight`, the numeric heads of
    /// FlexBase and FlexBaseAux) with one output is numeric; a `Categorical` distribution
    /// (`base.auxiliaryK.linear.weight`) with `d ≥ 2` outputs is a `d`-class categorical head. Which
    /// task a head predicts does not change the update, so heads get a task of their kind for
    /// naming only.
    fn from_state_dict(params: &Value, path: &str) -> Result<NameMap, ReplayError> {
        let obj = params.as_object().ok_or_else(|| ReplayError {
            field: path.into(),
            message: "not an object of tensors".into(),
        })?;
        let hh = tensor(field(params, "base.gru.weight_hh_l0", path)?, path)?;
        let width = match hh.shape.as_slice() {
            [r, c] if *c > 0 && *r == 3 * c => *c,
            s => {
                return err(
                    format!("{path}.base.gru.weight_hh_l0"),
                    format!("shape {s:?} is not [3H, H]"),
                )
            }
        };
        let mut groups: Vec<(String, Vec<String>)> = Vec::new();
        for name in obj.keys() {
            if TRUNK.iter().any(|(r, _)| r == name) {
                continue;
            }
            let prefix = name
                .strip_suffix(".weight")
                .or_else(|| name.strip_suffix(".bias"))
                .ok_or_else(|| ReplayError {
                    field: format!("{path}.{name}"),
                    message: "unknown tensor (expected the trunk's, or an auxiliary head's weight and bias)".into(),
                })?;
            match groups.iter_mut().find(|(p, _)| p == prefix) {
                Some((_, names)) => names.push(name.clone()),
                None => groups.push((prefix.to_string(), vec![name.clone()])),
            }
        }
        groups.sort_by_key(|(p, _)| natural_key(p));
        let mut heads = Vec::new();
        let mut head_names = Vec::new();
        for (prefix, _) in &groups {
            let wname = format!("{prefix}.weight");
            let w = tensor(field(params, &wname, path)?, &format!("{path}.{wname}"))?;
            let outputs = match w.shape.as_slice() {
                [o, c] if *c == width && *o >= 1 => *o,
                s => {
                    return err(
                        format!("{path}.{wname}"),
                        format!("shape {s:?} is not [outputs, {width}]"),
                    )
                }
            };
            let head = match (prefix.ends_with(".linear"), outputs) {
                (false, 1) => AuxHead {
                    task: AuxTask::GoalDistance,
                    kind: HeadKind::Numeric,
                },
                (true, 2..) => AuxHead {
                    task: if outputs == 2 {
                        AuxTask::LeftRight(Side::East)
                    } else {
                        AuxTask::FacedWall
                    },
                    kind: HeadKind::Categorical(outputs),
                },
                (linear, _) => {
                    return err(
                        format!("{path}.{wname}"),
                        format!(
                            "{outputs} outputs of a {} head: this project's heads are numeric with one output (a Linear) or categorical with at least two classes (a Categorical's `.linear`)",
                            if linear { "categorical" } else { "linear" }
                        ),
                    )
                }
            };
            heads.push(head);
            head_names.push(prefix.clone());
        }
        let mut spec = ModelSpec::for_tasks(width, &[]);
        spec.aux_heads = heads;
        let layout = spec.layout();
        let mut pairs: Vec<(String, String)> = TRUNK
            .iter()
            .map(|(r, o)| (r.to_string(), o.to_string()))
            .collect();
        for (k, (prefix, head)) in head_names.iter().zip(&spec.aux_heads).enumerate() {
            for part in ["weight", "bias"] {
                pairs.push((
                    format!("{prefix}.{part}"),
                    format!("aux{k}.{}.{part}", head.task.name()),
                ));
            }
        }
        Ok(NameMap {
            spec,
            layout,
            pairs,
        })
    }

    /// A state_dict-like object (name → tensor, or name → {key: tensor}) as one flat vector.
    fn flatten(
        &self,
        obj: &Value,
        path: &str,
        inner: Option<&str>,
    ) -> Result<Vec<f32>, ReplayError> {
        let mut flat = vec![0.0f32; self.layout.total];
        for (reference, ours) in &self.pairs {
            let entry = self
                .layout
                .get(ours)
                .unwrap_or_else(|| unreachable!("{ours} is in the layout built from these names"));
            let mut v = field(obj, reference, path)?;
            let mut p = format!("{path}.{reference}");
            if let Some(key) = inner {
                v = field(v, key, &p)?;
                p = format!("{p}.{key}");
            }
            let t = tensor(v, &p)?;
            if t.shape != entry.shape {
                return err(
                    p,
                    format!("shape {:?}, expected {:?}", t.shape, entry.shape),
                );
            }
            for (d, s) in flat[entry.offset..entry.offset + entry.len]
                .iter_mut()
                .zip(&t.values)
            {
                *d = *s as f32;
            }
        }
        Ok(flat)
    }
}

/// Options of the recorded run, read from its command line (`argv`).
#[derive(Debug, Clone, Default)]
struct Argv {
    flags: Vec<String>,
    /// `(flag, key, value)` of every `key=value` word, under the `--flag` it follows
    /// (`--env-kwargs`, `--aux-wrapper-kwargs`, `--nn-base-kwargs`: the reference's `ParseKwargs`).
    kwargs: Vec<(String, String, String)>,
}

impl Argv {
    fn read(doc: &Value) -> Result<Argv, ReplayError> {
        let words = field(doc, "argv", "")?
            .as_array()
            .and_then(|a| {
                a.iter()
                    .map(|w| w.as_str().map(str::to_string))
                    .collect::<Option<Vec<_>>>()
            })
            .ok_or_else(|| ReplayError {
                field: "argv".into(),
                message: "not a list of strings".into(),
            })?;
        // `--flag=value` is `--flag value`.
        let words: Vec<String> = words
            .into_iter()
            .flat_map(|w| match w.split_once('=') {
                Some((f, v)) if f.starts_with("--") => vec![f.to_string(), v.to_string()],
                _ => vec![w],
            })
            .collect();
        let mut kwargs = Vec::new();
        let mut flag = "";
        for w in &words {
            if w.starts_with("--") {
                flag = w;
            } else if let Some((k, v)) = w.split_once('=') {
                kwargs.push((flag.to_string(), k.to_string(), v.to_string()));
            }
        }
        Ok(Argv {
            flags: words,
            kwargs,
        })
    }

    /// The word after `--flag`.
    fn option(&self, flag: &str) -> Option<&str> {
        self.flags
            .iter()
            .position(|w| w == flag)
            .and_then(|i| self.flags.get(i + 1))
            .map(String::as_str)
    }

    fn has(&self, flag: &str) -> bool {
        self.flags.iter().any(|w| w == flag)
    }

    /// `key=value` of the environment's constructor (`--env-kwargs`).
    fn kwarg(&self, key: &str) -> Option<&str> {
        self.kwarg_of("--env-kwargs", key)
    }

    fn kwarg_of(&self, flag: &str, key: &str) -> Option<&str> {
        self.kwargs
            .iter()
            .find(|(f, k, _)| f == flag && k == key)
            .map(|(_, _, v)| v.as_str())
    }

    /// A boolean flag of the reference's argparse (`strtobool`, `nargs='?'`): absent → `default`,
    /// bare → `true`, else its value.
    fn boolean(&self, flag: &str, default: bool) -> Result<bool, ReplayError> {
        if !self.has(flag) {
            return Ok(default);
        }
        match self.option(flag).map(str::to_ascii_lowercase).as_deref() {
            None => Ok(true),
            Some(w) if w.starts_with("--") => Ok(true),
            Some("yes" | "true" | "t" | "y" | "1") => Ok(true),
            Some("no" | "false" | "f" | "n" | "0") => Ok(false),
            Some(v) => err(format!("argv {flag}"), format!("`{v}` is not a boolean")),
        }
    }

    fn number<T: std::str::FromStr>(&self, flag: &str, default: T) -> Result<T, ReplayError> {
        match self.option(flag) {
            None => Ok(default),
            Some(v) => v.parse().map_err(|_| ReplayError {
                field: format!("argv {flag}"),
                message: format!("`{v}` is not a number"),
            }),
        }
    }

    /// γ and, with `--use-gae`, λ (the reference's argparse defaults 0.99 and 0.95).
    fn returns(&self) -> Result<(f32, Option<f32>), ReplayError> {
        let gamma = self.number("--gamma", 0.99f32)?;
        let lambda = self.number("--gae-lambda", 0.95f32)?;
        Ok((gamma, self.has("--use-gae").then_some(lambda)))
    }
}

/// The code base that recorded a file, from its `source.repository`. Files without a `source` were
/// recorded at `liuandrew/ppo_aux` HEAD (the first fixtures of tests/fixtures/golden-update).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Recorder {
    /// `liuandrew/training-rl-algo`, the code the paper's experiments ran.
    TrainingRlAlgo,
    /// `liuandrew/ppo_aux`, the later revision.
    PpoAux,
}

fn recorder(doc: &Value) -> Result<Recorder, ReplayError> {
    let Some(source) = doc.get("source") else {
        return Ok(Recorder::PpoAux);
    };
    match field(source, "repository", "source")?.as_str() {
        Some("liuandrew/training-rl-algo") => Ok(Recorder::TrainingRlAlgo),
        Some("liuandrew/ppo_aux") => Ok(Recorder::PpoAux),
        other => err(
            "source.repository",
            format!("{other:?} is neither liuandrew/training-rl-algo nor liuandrew/ppo_aux"),
        ),
    }
}

/// The environment revision a recording was made with: `training-rl-algo` recordings are taken at
/// its pre-vectorised environment (commit 06329ab, the one the paper ran), `ppo_aux` ones at HEAD.
pub fn recorded_revision(doc: &Value) -> Result<Revision, ReplayError> {
    Ok(match recorder(doc)? {
        Recorder::TrainingRlAlgo => Revision::Training,
        Recorder::PpoAux => Revision::PpoAux,
    })
}

/// The auxiliary-loss code path of a recorded update (REFERENCE_SPEC §B.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AuxPath {
    /// training-rl-algo's default (`--use-new-aux` not given): `algo.PPO` over `RolloutStorage`,
    /// every target of the condition in one tensor, `L = ½·mean` over all its entries — numeric heads
    /// averaged. The path the paper's numeric tasks (GD, AD, TP) were trained with.
    Concatenated,
    /// `PPOAux` over `RolloutStorageAux` (training-rl-algo with `--use-new-aux`; ppo_aux HEAD's
    /// main.py always): one loss per head, summed — ½·MSE per numeric head, cross-entropy over the
    /// softmax probabilities per categorical head. The path of the paper's categorical tasks.
    PerHead,
}

fn aux_path(doc: &Value, argv: &Argv) -> Result<AuxPath, ReplayError> {
    Ok(match recorder(doc)? {
        Recorder::TrainingRlAlgo if !argv.boolean("--use-new-aux", false)? => AuxPath::Concatenated,
        _ => AuxPath::PerHead,
    })
}

/// The heads this project can replay on `aux_path`: its loss averages numeric heads (the
/// concatenated path) and sums categorical ones (the per-head path), as each path the study trained.
fn check_heads(spec: &ModelSpec, aux_path: AuxPath, path: &str) -> Result<(), ReplayError> {
    let numeric = spec.numeric_heads();
    let categorical = spec.aux_heads.len() - numeric;
    match aux_path {
        AuxPath::Concatenated if categorical > 0 => err(
            path,
            "a categorical head on training-rl-algo's old auxiliary path (algo.PPO regresses the sampled class with ½·MSE): no condition of the study trained that, and this project does not",
        ),
        AuxPath::PerHead if numeric > 1 => err(
            path,
            format!("{numeric} numeric heads on the per-head auxiliary path (PPOAux sums their ½·MSE losses): this project averages them, as the old path the paper trained AD (N/E) with"),
        ),
        _ => Ok(()),
    }
}

/// An update's `update_index`.
fn update_index(u: &Value, path: &str) -> Result<u64, ReplayError> {
    field(u, "update_index", path)?
        .as_u64()
        .ok_or_else(|| ReplayError {
            field: format!("{path}.update_index"),
            message: "not an update count".into(),
        })
}

/// The recording's `updates` list.
fn updates_of(doc: &Value) -> Result<&Vec<Value>, ReplayError> {
    field(doc, "updates", "")?
        .as_array()
        .ok_or_else(|| ReplayError {
            field: "updates".into(),
            message: "not a list".into(),
        })
}

fn hyper_f64(h: &Value, key: &str) -> Result<f64, ReplayError> {
    field(h, key, "hyper")?.as_f64().ok_or_else(|| ReplayError {
        field: format!("hyper.{key}"),
        message: "not a number".into(),
    })
}

fn hyper_usize(h: &Value, key: &str) -> Result<usize, ReplayError> {
    field(h, key, "hyper")?
        .as_u64()
        .and_then(|v| usize::try_from(v).ok())
        .filter(|&v| v > 0)
        .ok_or_else(|| ReplayError {
            field: format!("hyper.{key}"),
            message: "not a positive integer".into(),
        })
}

/// One replayed update's deviations from the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateReplay {
    pub update_index: u64,
    /// Weights after the update.
    pub max_dw: f64,
    /// Adam's first and second moments after the update.
    pub max_dadam: f64,
    /// Mean value, policy and entropy losses, last approx-KL, the clip fractions and the aux-loss sum.
    pub max_dloss: f64,
    /// Returns recomputed from rewards, masks and the bootstrap vs the stored ones.
    pub max_dreturns: f64,
    /// The rollout's stored values, log-probs and hidden states recomputed from the weights before.
    pub max_dforward: f64,
    /// The loss with the largest deviation.
    pub worst_loss: &'static str,
}

impl UpdateReplay {
    /// The update replays within [`TOLERANCE`]: weights (the criterion), and the returns
    /// relative to their size.
    pub fn ok(&self) -> bool {
        self.max_dw <= TOLERANCE && self.max_dreturns <= TOLERANCE
    }
}

/// Replays every update of a recorded file (parsed JSON) with `backend`.
pub fn replay_updates(doc: &Value, backend: BackendKind) -> Result<Vec<UpdateReplay>, ReplayError> {
    backend.available().map_err(unavailable)?;
    let hyper = field(doc, "hyper", "")?;
    let argv = Argv::read(doc)?;
    let (gamma, gae) = argv.returns()?;
    let epochs = hyper_usize(hyper, "ppo_epoch")?;
    let minibatches = hyper_usize(hyper, "num_mini_batch")?;
    let betas = field(hyper, "betas", "hyper")?
        .as_array()
        .and_then(|b| Some((b.first()?.as_f64()?, b.get(1)?.as_f64()?)))
        .ok_or_else(|| ReplayError {
            field: "hyper.betas".into(),
            message: "not two numbers".into(),
        })?;
    let clip_value_loss = field(hyper, "use_clipped_value_loss", "hyper")?
        .as_bool()
        .ok_or_else(|| ReplayError {
            field: "hyper.use_clipped_value_loss".into(),
            message: "not a boolean".into(),
        })?;
    let aux_path = aux_path(doc, &argv)?;
    let updates = updates_of(doc)?;
    let mut out = Vec::new();
    for (k, u) in updates.iter().enumerate() {
        let path = format!("updates[{k}]");
        let names = NameMap::from_state_dict(
            field(u, "params_before", &path)?,
            &format!("{path}.params_before"),
        )?;
        check_heads(&names.spec, aux_path, &format!("{path}.params_before"))?;
        let settings = UpdateSettings {
            loss: LossConfig {
                clip: hyper_f64(hyper, "clip_param")? as f32,
                clip_value_loss,
                categorical: CategoricalLoss::DoubleSoftmax,
                numeric: NumericLoss::HalfMse,
            },
            weights: LossWeights {
                policy: 1.0,
                value: hyper_f64(hyper, "value_loss_coef")? as f32,
                entropy: hyper_f64(hyper, "entropy_coef")? as f32,
                aux: if names.spec.aux_heads.is_empty() {
                    0.0
                } else {
                    hyper_f64(hyper, "auxiliary_loss_coef")? as f32
                },
            },
            max_grad_norm: hyper_f64(hyper, "max_grad_norm")? as f32,
        };
        out.push(replay_update(
            u,
            &path,
            &names,
            &settings,
            (epochs, minibatches),
            (
                hyper_f64(hyper, "lr")? as f32,
                hyper_f64(hyper, "eps")? as f32,
                betas,
            ),
            (gamma, gae),
            backend,
        )?);
    }
    Ok(out)
}

/// The recorded rollout storage as this project's [`Storage`] (returns left to recompute).
fn read_storage(
    roll: &Value,
    path: &str,
    spec: &ModelSpec,
) -> Result<(Storage, Vec<f64>), ReplayError> {
    let obs = tensor(field(roll, "obs", path)?, &format!("{path}.obs"))?;
    let (t1, n) = match obs.shape.as_slice() {
        [t1, n, i] if *t1 >= 2 && *n >= 1 && *i == spec.obs_dim => (*t1, *n),
        s => {
            return err(
                format!("{path}.obs"),
                format!("shape {s:?} is not [T+1, N, {}]", spec.obs_dim),
            )
        }
    };
    let t = t1 - 1;
    let w = spec.width;
    let heads = spec.aux_heads.len();
    let mut s = Storage::new(n, t, spec.obs_dim, w, heads);
    s.obs = f32s(&obs.values);
    s.hidden = f32s(&tensor_of_shape(
        roll,
        "recurrent_hidden_states",
        path,
        &[t1, n, w],
    )?);
    s.masks = f32s(&tensor_of_shape(roll, "masks", path, &[t1, n, 1])?);
    let actions = tensor_of_shape(roll, "actions", path, &[t, n, 1])?;
    s.actions = actions
        .iter()
        .map(|&a| {
            (a >= 0.0 && a < spec.actions as f64 && a.fract() == 0.0)
                .then_some(a as u8)
                .ok_or_else(|| ReplayError {
                    field: format!("{path}.actions"),
                    message: format!("{a} is not an action index below {}", spec.actions),
                })
        })
        .collect::<Result<_, _>>()?;
    s.log_probs = f32s(&tensor_of_shape(
        roll,
        "action_log_probs",
        path,
        &[t, n, 1],
    )?);
    s.values = f32s(&tensor_of_shape(roll, "value_preds", path, &[t1, n, 1])?);
    s.rewards = f32s(&tensor_of_shape(roll, "rewards", path, &[t, n, 1])?);
    let returns = match roll.get("returns") {
        Some(_) => tensor_of_shape(roll, "returns", path, &[t1, n, 1])?,
        None => Vec::new(),
    };
    if heads > 0 {
        s.aux_targets = read_aux_truths(roll, path, spec, t, n)?;
    }
    Ok((s, returns))
}

/// `auxiliary_truths`: one `[T, N, k]` tensor per head (or one tensor for all), as per-sample targets
/// in head order; categorical labels must be class indices.
fn read_aux_truths(
    roll: &Value,
    path: &str,
    spec: &ModelSpec,
    t: usize,
    n: usize,
) -> Result<Vec<f32>, ReplayError> {
    let p = format!("{path}.auxiliary_truths");
    let v = field(roll, "auxiliary_truths", path)?;
    let parts: Vec<Tensor> = match v.as_array() {
        Some(list) => list
            .iter()
            .enumerate()
            .map(|(k, x)| tensor(x, &format!("{p}[{k}]")))
            .collect::<Result<_, _>>()?,
        None => vec![tensor(v, &p)?],
    };
    let mut widths = Vec::new();
    for (k, part) in parts.iter().enumerate() {
        match part.shape.as_slice() {
            [a, b, c] if *a == t && *b == n => widths.push(*c),
            s => {
                return err(
                    format!("{p}[{k}]"),
                    format!("shape {s:?} is not [{t}, {n}, k]"),
                )
            }
        }
    }
    let heads = spec.aux_heads.len();
    if widths.iter().sum::<usize>() != heads {
        return err(
            p,
            format!(
                "{} targets per sample for {heads} auxiliary heads",
                widths.iter().sum::<usize>()
            ),
        );
    }
    let mut out = Vec::with_capacity(t * n * heads);
    for s in 0..t * n {
        for (part, &c) in parts.iter().zip(&widths) {
            out.extend(part.values[s * c..(s + 1) * c].iter().map(|&x| x as f32));
        }
    }
    for (s, chunk) in out.chunks(heads).enumerate() {
        for (y, head) in chunk.iter().zip(&spec.aux_heads) {
            if let HeadKind::Categorical(c) = head.kind {
                if !(y.fract() == 0.0 && *y >= 0.0 && (*y as usize) < c) {
                    return err(
                        p,
                        format!("sample {s}: label {y} is not a class index below {c}"),
                    );
                }
            }
        }
    }
    Ok(out)
}

/// Runs the policy over the stored rollout from the stored hidden states: the largest deviation of
/// values, log-probs of the taken actions and GRU outputs from the stored ones, and `V(obs[T])`.
fn recompute_forward(
    backend: &mut Backend,
    params: &[f32],
    s: &Storage,
    spec: &ModelSpec,
) -> (f64, Vec<f32>) {
    let (n, w, i, a) = (s.envs, s.width, s.obs_dim, spec.actions);
    let mut worst = 0.0f64;
    let mut logits = vec![0.0f32; n * a];
    let mut values = vec![0.0f32; n];
    for t in 0..=s.steps {
        let mut h = s.hidden[t * n * w..(t + 1) * n * w].to_vec();
        for (b, hb) in h.chunks_exact_mut(w).enumerate() {
            let m = s.masks[t * n + b];
            hb.iter_mut().for_each(|v| *v *= m);
        }
        backend.act(
            params,
            &s.obs[t * n * i..(t + 1) * n * i],
            &mut h,
            &mut logits,
            &mut values,
            None,
        );
        if t == s.steps {
            return (worst, values);
        }
        let stored_h = &s.hidden[(t + 1) * n * w..(t + 2) * n * w];
        worst = worst.max(max_abs_diff(
            h.iter().map(|&x| f64::from(x)),
            stored_h.iter().map(|&x| f64::from(x)),
        ));
        for b in 0..n {
            let lg = &logits[b * a..(b + 1) * a];
            let max = lg.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let lse = max + lg.iter().map(|l| (l - max).exp()).sum::<f32>().ln();
            let act = usize::from(s.actions[t * n + b]);
            let dl = f64::from(lg[act] - lse) - f64::from(s.log_probs[t * n + b]);
            let dv = f64::from(values[b]) - f64::from(s.values[t * n + b]);
            worst = worst.max(dl.abs()).max(dv.abs());
        }
    }
    unreachable!("the loop returns at t = steps")
}

#[allow(clippy::too_many_arguments)]
fn replay_update(
    u: &Value,
    path: &str,
    names: &NameMap,
    settings: &UpdateSettings,
    (epochs, minibatches): (usize, usize),
    (lr, eps, (beta1, beta2)): (f32, f32, (f64, f64)),
    (gamma, gae): (f32, Option<f32>),
    backend_kind: BackendKind,
) -> Result<UpdateReplay, ReplayError> {
    let spec = &names.spec;
    let mut params = names.flatten(
        field(u, "params_before", path)?,
        &format!("{path}.params_before"),
        None,
    )?;
    let want_params = names.flatten(
        field(u, "params_after", path)?,
        &format!("{path}.params_after"),
        None,
    )?;
    let adam_state = |key: &str| -> Result<(u64, Vec<f32>, Vec<f32>), ReplayError> {
        let p = format!("{path}.{key}");
        let obj = field(u, key, path)?;
        let m = names.flatten(obj, &p, Some("exp_avg"))?;
        let v = names.flatten(obj, &p, Some("exp_avg_sq"))?;
        let mut steps = names.pairs.iter().map(|(r, _)| {
            let sp = format!("{p}.{r}");
            field(obj, r, &p)
                .and_then(|e| field(e, "step", &sp))
                .and_then(|s| {
                    s.as_f64().ok_or_else(|| ReplayError {
                        field: format!("{sp}.step"),
                        message: "not a number".into(),
                    })
                })
        });
        let first = steps.next().unwrap_or(Ok(0.0))?;
        for s in steps {
            if s? != first {
                return err(p, "Adam steps differ between tensors");
            }
        }
        if !(first >= 0.0 && first.fract() == 0.0) {
            return err(p, format!("step {first} is not a count"));
        }
        Ok((first as u64, m, v))
    };
    let (step, m, v) = adam_state("adam_before")?;
    let (step_after, want_m, want_v) = adam_state("adam_after")?;
    let mut adam = Adam::new(params.len(), lr, eps);
    adam.beta1 = beta1;
    adam.beta2 = beta2;
    adam.step = step;
    adam.m = m;
    adam.v = v;

    let roll_path = format!("{path}.rollout");
    let (mut storage, stored_returns) = read_storage(field(u, "rollout", path)?, &roll_path, spec)?;
    if stored_returns.is_empty() {
        return err(format!("{roll_path}.returns"), "missing");
    }
    if storage.envs % minibatches != 0 {
        return err(
            "hyper.num_mini_batch",
            format!("{minibatches} does not divide {} envs", storage.envs),
        );
    }
    let mut backend = Backend::new(backend_kind, spec.clone()).map_err(unavailable)?;
    let (max_dforward, bootstrap) = recompute_forward(&mut backend, &params, &storage, spec);
    let n = storage.envs;
    let t = storage.steps;
    // The update bootstraps from the stored V(obs[T]); ours is compared with it as part of the forward.
    storage.values[t * n..].copy_from_slice(&f32s(&stored_returns[t * n..]));
    let dboot = max_abs_diff(
        bootstrap.iter().map(|&x| f64::from(x)),
        stored_returns[t * n..].iter().copied(),
    );
    storage.compute_returns(gamma, gae);
    let max_dreturns = stored_returns
        .iter()
        .zip(&storage.returns)
        .map(|(r, o)| (r - f64::from(*o)).abs() / r.abs().max(1.0))
        .fold(0.0, f64::max);
    let advantages = storage.normalized_advantages();

    let perms_v = field(u, "perms", path)?;
    let perms: Vec<Vec<usize>> = perms_v
        .as_array()
        .and_then(|ps| {
            ps.iter()
                .map(|p| {
                    p.as_array()?
                        .iter()
                        .map(|x| x.as_u64().and_then(|x| usize::try_from(x).ok()))
                        .collect::<Option<Vec<usize>>>()
                })
                .collect::<Option<Vec<_>>>()
        })
        .ok_or_else(|| ReplayError {
            field: format!("{path}.perms"),
            message: "not a list of index lists".into(),
        })?;
    if perms.len() != epochs {
        return err(
            format!("{path}.perms"),
            format!("{} permutations for {epochs} epochs", perms.len()),
        );
    }
    for (e, p) in perms.iter().enumerate() {
        let mut sorted = p.clone();
        sorted.sort_unstable();
        if sorted != (0..n).collect::<Vec<_>>() {
            return err(
                format!("{path}.perms[{e}]"),
                format!("not a permutation of 0..{n}"),
            );
        }
    }

    let phase = ppo_epochs(
        &mut backend,
        &mut params,
        &mut adam,
        &storage,
        &advantages,
        &perms,
        minibatches,
        settings,
        &mut Scratch::default(),
    );

    let returned = field(u, "returned", path)?
        .as_array()
        .ok_or_else(|| ReplayError {
            field: format!("{path}.returned"),
            message: "not a list".into(),
        })?;
    let num = |k: usize, what: &str| -> Result<f64, ReplayError> {
        returned
            .get(k)
            .and_then(Value::as_f64)
            .ok_or_else(|| ReplayError {
                field: format!("{path}.returned[{k}]"),
                message: format!("missing {what}"),
            })
    };
    let clip_fracs: Vec<f64> = returned
        .get(4)
        .and_then(Value::as_array)
        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<_>>>())
        .ok_or_else(|| ReplayError {
            field: format!("{path}.returned[4]"),
            message: "missing the clip fractions".into(),
        })?;
    if clip_fracs.len() != phase.clip_fractions.len() {
        return err(
            format!("{path}.returned[4]"),
            format!(
                "{} clip fractions for {} minibatch steps",
                clip_fracs.len(),
                phase.clip_fractions.len()
            ),
        );
    }
    let mut losses = [
        ("value", (phase.value - num(0, "the value loss")?).abs()),
        ("policy", (phase.policy - num(1, "the policy loss")?).abs()),
        ("entropy", (phase.entropy - num(2, "the entropy")?).abs()),
        (
            "approx_kl",
            (phase.approx_kl - num(3, "the approx-KL")?).abs(),
        ),
        (
            "clip_fraction",
            max_abs_diff(
                phase.clip_fractions.iter().map(|&c| f64::from(c)),
                clip_fracs.iter().copied(),
            ),
        ),
        (
            "aux_sum",
            (phase.aux_sum - num(5, "the aux-loss sum")?).abs(),
        ),
    ];
    losses.sort_by(|a, b| b.1.total_cmp(&a.1));
    let max_dadam = if step_after == adam.step {
        max_abs_diff(
            adam.m.iter().chain(&adam.v).map(|&x| f64::from(x)),
            want_m.iter().chain(&want_v).map(|&x| f64::from(x)),
        )
    } else {
        f64::INFINITY
    };
    Ok(UpdateReplay {
        update_index: update_index(u, path)?,
        max_dw: max_abs_diff(
            params.iter().map(|&x| f64::from(x)),
            want_params.iter().map(|&x| f64::from(x)),
        ),
        max_dadam,
        max_dloss: losses[0].1,
        worst_loss: losses[0].0,
        max_dreturns,
        max_dforward: max_dforward.max(dboot),
    })
}

/// One replayed rollout's deviations from the reference; `None` where the recording does not hold
/// that tensor for this update (a long recording may keep the large ones for a few updates only).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RolloutReplay {
    pub update_index: u64,
    pub max_dobs: Option<f64>,
    pub max_dreward: Option<f64>,
    /// Masks are 0 or 1: any difference is an episode boundary in the wrong place.
    pub mask_mismatches: Option<usize>,
    pub max_dvalue: Option<f64>,
    pub max_dlogp: Option<f64>,
    pub max_dh: Option<f64>,
    /// The auxiliary targets the collection stored (terminal prediction's running mean included).
    pub max_daux: Option<f64>,
}

impl RolloutReplay {
    pub fn ok(&self) -> bool {
        self.mask_mismatches.unwrap_or(0) == 0
            && [
                self.max_dobs,
                self.max_dreward,
                self.max_dvalue,
                self.max_dlogp,
                self.max_dh,
                self.max_daux,
            ]
            .iter()
            .flatten()
            .all(|d| *d <= TOLERANCE)
    }
}

/// The training configuration of a recorded rollout, from its command line.
fn rollout_config(argv: &Argv, width: usize, revision: Revision) -> Result<PpoConfig, ReplayError> {
    let (gamma, _) = argv.returns()?;
    let mut c = TrainParams {
        revision,
        width,
        envs: argv.number("--num-processes", 16usize)?,
        num_steps: Some(argv.number("--num-steps", 5usize)?),
        seed: argv.number("--seed", 1u32)?,
        minibatches: 1,
        gamma: f64::from(gamma),
        ..TrainParams::default()
    };
    for (key, want) in [
        ("task_structure", "2"),
        ("num_rays", "12"),
        ("fov", "1"),
        ("num_objects", "0"),
        ("character_reset_pos", "1"),
    ] {
        if let Some(v) = argv.kwarg(key) {
            if v != want {
                return err(
                    format!("argv {key}"),
                    format!("`{v}` is not supported (the study used {want})"),
                );
            }
        }
    }
    if let Some(v) = argv.kwarg("wall_colors") {
        c.wall_colors = v
            .parse::<f64>()
            .ok()
            .and_then(|code| WallColours::ALL.into_iter().find(|w| w.code() == code))
            .map(|w| Some(w.code()))
            .ok_or_else(|| ReplayError {
                field: "argv wall_colors".into(),
                message: format!("`{v}` is not a wall_colors code (1, 2, 2.5, 3, 3.5 or 4)"),
            })?;
    }
    let side = match argv.kwarg("poster") {
        None | Some("False") | Some("None") => None,
        Some("0") => Some(Side::East),
        Some("1") => Some(Side::North),
        Some("2") => Some(Side::West),
        Some("3") => Some(Side::South),
        Some(v) => {
            return err(
                "argv poster",
                format!("`{v}` is not a poster code (False, 0–3)"),
            )
        }
    };
    // Reward shaping by the recording code's keywords (§A.12: at HEAD `explore` gives no bonus).
    let rew = argv.kwarg("rew_structure").unwrap_or("goal");
    let bonus = argv.kwarg("sub_goal_reward");
    let mut tasks = match (rew, revision) {
        ("goal", _) | ("explore", Revision::PpoAux) => vec![],
        ("dist", _) if bonus.is_none_or(|b| b.parse::<f64>() == Ok(0.0015)) => {
            vec![AuxTask::DistanceReward]
        }
        ("explore", Revision::Training) | ("explorebonus", _)
            if bonus.is_none_or(|b| b.parse::<f64>() == Ok(0.01)) =>
        {
            vec![AuxTask::ExploreBonus]
        }
        _ => {
            return err(
                "argv rew_structure",
                format!(
                    "`{rew}` with sub_goal_reward {bonus:?} is not a reward structure of the study"
                ),
            )
        }
    };
    tasks.extend(recorded_aux_tasks(argv)?);
    c.poster = Some(Poster(side));
    c.aux = AuxTasks(tasks);
    let steps = c.num_steps.unwrap_or_default();
    c.total_steps = c
        .envs
        .checked_mul(steps)
        .and_then(|b| (b as u64).checked_mul(1_000_000))
        .ok_or_else(|| ReplayError {
            field: "argv --num-processes".into(),
            message: format!("{} envs × {steps} steps is too large", c.envs),
        })?;
    c.to_config().map_err(|e| ReplayError {
        field: format!("argv ({})", e.field),
        message: e.message,
    })
}

/// A list keyword of the reference's `ParseKwargs` (`[2,2]`, `[0,None]`), `None` as `None`.
fn int_list(v: &str, field: &str) -> Result<Vec<Option<i64>>, ReplayError> {
    let inner = v
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .ok_or_else(|| ReplayError {
            field: field.into(),
            message: format!("`{v}` is not a list"),
        })?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|w| !w.is_empty())
        .map(|w| match w {
            "None" => Ok(None),
            _ => w.parse().map(Some).map_err(|_| ReplayError {
                field: field.into(),
                message: format!("`{w}` in `{v}` is not an integer or None"),
            }),
        })
        .collect()
}

/// The supervised tasks of a recorded run in the order of their targets: the env's
/// (`--env-kwargs auxiliary_tasks=… auxiliary_task_args=…`, task ids of `get_auxiliary_output`), then
/// the vector wrapper's (`--aux-wrapper-kwargs auxiliary_tasks=[0]`: terminal prediction, appended
/// after the env's targets).
fn recorded_aux_tasks(argv: &Argv) -> Result<Vec<AuxTask>, ReplayError> {
    let list = |flag: &str, key: &str| -> Result<Vec<Option<i64>>, ReplayError> {
        argv.kwarg_of(flag, key)
            .map_or(Ok(Vec::new()), |v| int_list(v, &format!("argv {key}")))
    };
    let side = |arg: Option<i64>| match arg.unwrap_or(0) {
        0 => Ok(Side::East),
        1 => Ok(Side::North),
        2 => Ok(Side::West),
        3 => Ok(Side::South),
        a => err("argv auxiliary_task_args", format!("wall {a} is not 0–3")),
    };
    let ids = list("--env-kwargs", "auxiliary_tasks")?;
    let args = list("--env-kwargs", "auxiliary_task_args")?;
    let mut tasks = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        let arg = args.get(i).copied().flatten();
        tasks.push(match id {
            Some(2) => AuxTask::AngleDistance(side(arg)?),
            Some(3) => AuxTask::GoalDistance,
            Some(4) => AuxTask::FacedWall,
            Some(5) => AuxTask::LeftRight(side(arg)?),
            Some(6) => AuxTask::QuadrantPosition,
            _ => {
                return err(
                    "argv auxiliary_tasks",
                    format!(
                        "env task {id:?} is not one of the study's (2 AD, 3 GD, 4 FW, 5 LR, 6 QP)"
                    ),
                )
            }
        });
    }
    match argv.kwarg_of("--aux-wrapper-kwargs", "auxiliary_tasks") {
        None => {}
        Some("['terminal']") => tasks.push(AuxTask::TerminalPrediction),
        Some(v) => {
            for id in int_list(v, "argv --aux-wrapper-kwargs auxiliary_tasks")? {
                match id {
                    Some(0) => tasks.push(AuxTask::TerminalPrediction),
                    _ => {
                        return err(
                            "argv --aux-wrapper-kwargs auxiliary_tasks",
                            format!("wrapper task {id:?} is not 0 (terminal prediction)"),
                        )
                    }
                }
            }
        }
    }
    Ok(tasks)
}

fn max_abs_diff_f32(a: &[f32], b: &[f32]) -> f64 {
    max_abs_diff(
        a.iter().map(|&x| f64::from(x)),
        b.iter().map(|&x| f64::from(x)),
    )
}

/// A rollout tensor of the given shape if the recording holds it for this update.
fn optional_tensor(
    roll: &Value,
    key: &str,
    path: &str,
    shape: &[usize],
) -> Result<Option<Vec<f32>>, ReplayError> {
    match roll.get(key) {
        None => Ok(None),
        Some(_) => Ok(Some(f32s(&tensor_of_shape(roll, key, path, shape)?))),
    }
}

/// Replays a recorded rollout collection: envs seeded as recorded, the recorded actions of every
/// update, normalisation as in training, and the supervised targets of the recorded condition
/// (from `argv`, terminal prediction's running mean included). Each update's `rollout.actions` is
/// required; every other tensor is compared where the update holds it, values, log-probs and
/// hidden states with the weights of its `params`, which must then be there too (the weights do
/// not change what the envs do: the actions are given).
pub fn replay_rollouts(
    doc: &Value,
    revision: Revision,
    backend: BackendKind,
) -> Result<Vec<RolloutReplay>, ReplayError> {
    backend.available().map_err(unavailable)?;
    let argv = Argv::read(doc)?;
    let updates = updates_of(doc)?;
    let width = updates
        .iter()
        .enumerate()
        .find_map(|(k, u)| u.get("params").map(|p| (k, p)))
        .map(|(k, p)| NameMap::from_state_dict(p, &format!("updates[{k}].params")))
        .transpose()?
        .map(|names| names.spec.width)
        .ok_or_else(|| ReplayError {
            field: "updates".into(),
            message: "no update records the weights (`params`) the policy acted with".into(),
        })?;
    let mut config = rollout_config(&argv, width, revision)?;
    config.params.backend = backend;
    let spec = config.model_spec();
    let (n, t, i, w) = (config.params.envs, config.num_steps, spec.obs_dim, width);
    // Checked before the envs are built, so a wrong argv costs no memory.
    if let Some(u) = updates.first() {
        tensor_of_shape(
            field(u, "rollout", "updates[0]")?,
            "actions",
            "updates[0].rollout",
            &[t, n, 1],
        )?;
    }
    let mut tr = Trainer::new(config).map_err(|e| ReplayError {
        field: format!("argv ({})", e.field),
        message: e.message,
    })?;
    let mut out = Vec::new();
    // Whether the previous rollout ran with its recorded weights: else the hidden states it handed
    // on are this replay's guess, and an update recording its own start states starts from those.
    let mut carried = true;
    for (k, u) in updates.iter().enumerate() {
        let path = format!("updates[{k}]");
        let roll_path = format!("{path}.rollout");
        let roll = field(u, "rollout", &path)?;
        let with_params = match u.get("params") {
            None => false,
            Some(p) => {
                let pp = format!("{path}.params");
                let names = NameMap::from_state_dict(p, &pp)?;
                let kinds = |s: &ModelSpec| s.aux_heads.iter().map(|h| h.kind).collect::<Vec<_>>();
                if names.spec.width != w || kinds(&names.spec) != kinds(&spec) {
                    return err(
                        pp,
                        format!(
                            "width {} with heads {:?}, but argv trains width {w} with heads {:?} ({})",
                            names.spec.width,
                            kinds(&names.spec),
                            kinds(&spec),
                            spec.aux_heads.iter().map(|h| h.task.name()).collect::<Vec<_>>().join(", ")
                        ),
                    );
                }
                tr.params = names.flatten(p, &pp, None)?;
                true
            }
        };
        let actions = tensor_of_shape(roll, "actions", &roll_path, &[t, n, 1])?;
        let actions: Vec<u8> = actions
            .iter()
            .map(|&a| {
                (a >= 0.0 && a < spec.actions as f64 && a.fract() == 0.0)
                    .then_some(a as u8)
                    .ok_or_else(|| ReplayError {
                        field: format!("{roll_path}.actions"),
                        message: format!("{a} is not an action index below {}", spec.actions),
                    })
            })
            .collect::<Result<_, _>>()?;
        let obs = optional_tensor(roll, "obs", &roll_path, &[t + 1, n, i])?;
        let rewards = optional_tensor(roll, "rewards", &roll_path, &[t, n, 1])?;
        let masks = optional_tensor(roll, "masks", &roll_path, &[t + 1, n, 1])?;
        let values = optional_tensor(roll, "value_preds", &roll_path, &[t + 1, n, 1])?;
        let logp = optional_tensor(roll, "action_log_probs", &roll_path, &[t, n, 1])?;
        let hidden = optional_tensor(roll, "recurrent_hidden_states", &roll_path, &[t + 1, n, w])?;
        let aux = match (roll.get("auxiliary_truths"), spec.aux_heads.is_empty()) {
            (None, _) | (Some(_), true) => None,
            (Some(_), false) => Some(read_aux_truths(roll, &roll_path, &spec, t, n)?),
        };
        if !with_params && (values.is_some() || logp.is_some() || hidden.is_some()) {
            return err(
                format!("{path}.params"),
                "missing: values, log-probs and hidden states are compared with the weights that computed them",
            );
        }
        let start = hidden.as_ref().filter(|_| !carried).map(|h| &h[..n * w]);
        let got = tr
            .replay_rollout(&actions, start)
            .map_err(|e| ReplayError {
                field: format!("{roll_path}.actions"),
                message: e.message,
            })?;
        carried = with_params;
        out.push(RolloutReplay {
            update_index: update_index(u, &path)?,
            max_dobs: obs.map(|o| max_abs_diff_f32(&got.obs, &o)),
            max_dreward: rewards.map(|r| max_abs_diff_f32(&got.rewards, &r)),
            mask_mismatches: masks
                .map(|m| got.masks.iter().zip(&m).filter(|(a, b)| a != b).count()),
            max_dvalue: values.map(|v| max_abs_diff_f32(&got.values[..t * n], &v[..t * n])),
            max_dlogp: logp.map(|l| max_abs_diff_f32(&got.log_probs, &l)),
            max_dh: hidden.map(|h| max_abs_diff_f32(&got.hidden, &h)),
            max_daux: aux.map(|a| max_abs_diff_f32(&got.aux_targets, &a)),
        });
    }
    Ok(out)
}
