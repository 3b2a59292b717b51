//! A trained policy from stored tables: the weights and observation statistics of one checkpoint
//! (a `train` or `checkpoint` instance's `checkpoints` and `obs_rms` tables), acting on raw
//! observations deterministically (arg-max, ties to the lowest index, as the analyses do, §C.4) or
//! by sampling, on either backend. Observation normalisation is frozen at the checkpoint's statistics.
//!
//! Also: choosing checkpoints by update index or env step (§E.1).

use super::model::{AuxHead, HeadKind, ModelSpec};
use super::normalize::{normalize_obs, RunningMeanStd};
use super::{Backend, BackendKind};
use crate::aux_tasks::{parse_condition, AuxKind};
use crate::maze::rng::FastRng;
use crate::schemas::train::{Checkpoints, ObsRms};
use crate::table::{Table, TableError};

/// A checkpoint that cannot be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("checkpoint tables: {0}")]
    Table(#[from] TableError),
    #[error("no checkpoint at update {update} (saved: {saved:?})")]
    NoSuchUpdate { update: u64, saved: Vec<u64> },
    #[error("checkpoint at update {update}: {message}")]
    Malformed { update: u64, message: String },
    #[error(transparent)]
    Backend(#[from] super::TchUnavailable),
}

/// How a policy picks actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// Arg-max probability, ties to the lowest index (evaluation and analyses).
    Deterministic,
    /// Sampled from the categorical distribution.
    Sample,
}

/// One checkpoint, ready to act.
pub struct Policy {
    pub spec: ModelSpec,
    pub params: Vec<f32>,
    pub obs_rms: RunningMeanStd,
    pub update: u64,
    pub env_steps: u64,
    backend: Backend,
    logits: Vec<f32>,
    norm: Vec<f32>,
}

/// The network's shape from a checkpoint's tensor names and shapes (width from the GRU, one head per
/// `aux{k}.{task}.weight`).
fn spec_from(
    names: &[&String],
    shapes: &[&Vec<u64>],
    update: u64,
) -> Result<ModelSpec, PolicyError> {
    let bad = |message: String| PolicyError::Malformed { update, message };
    let hh = names
        .iter()
        .position(|n| n.as_str() == "gru.weight_hh")
        .ok_or_else(|| bad("no gru.weight_hh tensor".into()))?;
    let width = match shapes[hh].as_slice() {
        [r, c] if *c > 0 && *r == 3 * c => *c as usize,
        s => return Err(bad(format!("gru.weight_hh has shape {s:?}"))),
    };
    let mut heads: Vec<(usize, AuxHead)> = Vec::new();
    for (n, shape) in names.iter().zip(shapes) {
        let Some(rest) = n.strip_prefix("aux") else {
            continue;
        };
        let Some((k, tail)) = rest.split_once('.') else {
            continue;
        };
        let Some(task_name) = tail.strip_suffix(".weight") else {
            continue;
        };
        let k: usize = k.parse().map_err(|_| bad(format!("tensor {n}")))?;
        let task = match parse_condition(task_name)
            .map_err(|e| bad(e.to_string()))?
            .as_slice()
        {
            [t] => *t,
            _ => return Err(bad(format!("tensor {n} names no single task"))),
        };
        let kind = match task.kind() {
            AuxKind::Numeric => HeadKind::Numeric,
            AuxKind::Categorical { classes } => HeadKind::Categorical(classes),
            AuxKind::Reward => return Err(bad(format!("{n}: a reward task has no head"))),
        };
        if shape.first().copied() != Some(AuxHead { task, kind }.outputs() as u64) {
            return Err(bad(format!("{n} has shape {shape:?}")));
        }
        heads.push((k, AuxHead { task, kind }));
    }
    heads.sort_by_key(|(k, _)| *k);
    if heads.iter().enumerate().any(|(i, (k, _))| i != *k) {
        return Err(bad(format!(
            "auxiliary heads numbered {:?}, expected 0, 1, …",
            heads.iter().map(|(k, _)| *k).collect::<Vec<_>>()
        )));
    }
    let mut spec = ModelSpec::for_tasks(width, &[]);
    spec.aux_heads = heads.into_iter().map(|(_, h)| h).collect();
    Ok(spec)
}

impl Policy {
    /// The checkpoint saved after update `update`, from a train or checkpoint instance's
    /// `checkpoints` and `obs_rms` tables as read from their files.
    pub fn load(
        checkpoints: &Table,
        obs_rms: &Table,
        update: u64,
        backend: BackendKind,
    ) -> Result<Policy, PolicyError> {
        Policy::from_rows(
            &Checkpoints::from_table(checkpoints)?,
            &ObsRms::from_table(obs_rms)?,
            update,
            backend,
        )
    }

    /// The checkpoint saved after update `update`, from the tables' rows as their contracts read
    /// them (what the stages that read checkpoints hold).
    pub fn from_rows(
        checkpoints: &Checkpoints,
        obs_rms: &ObsRms,
        update: u64,
        backend: BackendKind,
    ) -> Result<Policy, PolicyError> {
        let updates = &checkpoints.update;
        let names = &checkpoints.param;
        // One row per tensor: a checkpoint stage's table repeats an update's rows when two requested
        // steps select the same update.
        let mut rows: Vec<usize> = Vec::new();
        for r in (0..updates.len()).filter(|&r| updates[r] == update) {
            if !rows.iter().any(|&q| names[q] == names[r]) {
                rows.push(r);
            }
        }
        if rows.is_empty() {
            let mut saved = updates.clone();
            saved.dedup();
            return Err(PolicyError::NoSuchUpdate { update, saved });
        }
        let (shapes, values) = (&checkpoints.shape, &checkpoints.values);
        let row_names: Vec<&String> = rows.iter().map(|&r| &names[r]).collect();
        let row_shapes: Vec<&Vec<u64>> = rows.iter().map(|&r| &shapes[r]).collect();
        let spec = spec_from(&row_names, &row_shapes, update)?;
        let layout = spec.layout();
        let mut params = vec![0.0f32; layout.total];
        let mut filled = vec![false; layout.entries.len()];
        for &r in &rows {
            let k = layout
                .entries
                .iter()
                .position(|e| e.name == names[r])
                .ok_or_else(|| PolicyError::Malformed {
                    update,
                    message: format!("unexpected tensor {}", names[r]),
                })?;
            let e = &layout.entries[k];
            if values[r].len() != e.len {
                return Err(PolicyError::Malformed {
                    update,
                    message: format!(
                        "{} has {} values, expected {}",
                        names[r],
                        values[r].len(),
                        e.len
                    ),
                });
            }
            params[e.offset..e.offset + e.len].copy_from_slice(&values[r]);
            filled[k] = true;
        }
        if let Some(k) = filled.iter().position(|f| !f) {
            return Err(PolicyError::Malformed {
                update,
                message: format!("tensor {} is missing", layout.entries[k].name),
            });
        }
        let env_steps = checkpoints.env_steps[rows[0]];
        let r = obs_rms
            .update
            .iter()
            .position(|&u| u == update)
            .ok_or_else(|| PolicyError::Malformed {
                update,
                message: "no observation statistics for this update".into(),
            })?;
        let mut rms = RunningMeanStd::new(spec.obs_dim);
        rms.mean.clone_from(&obs_rms.mean[r]);
        rms.var.clone_from(&obs_rms.var[r]);
        rms.count = obs_rms.count[r];
        if rms.mean.len() != spec.obs_dim || rms.var.len() != spec.obs_dim {
            return Err(PolicyError::Malformed {
                update,
                message: format!("observation statistics of size {}", rms.mean.len()),
            });
        }
        Ok(Policy {
            backend: Backend::new(backend, spec.clone())?,
            spec,
            params,
            obs_rms: rms,
            update,
            env_steps,
            logits: Vec::new(),
            norm: Vec::new(),
        })
    }

    /// One step for `n` envs: `raw_obs` is `n × obs_dim` (unnormalised), `h` the `n × width` hidden
    /// states (zero at an episode start; updated in place). Fills `out` for the `n` envs.
    pub fn act(
        &mut self,
        raw_obs: &[f64],
        h: &mut [f32],
        mode: ActionMode,
        rng: &mut FastRng,
        out: &mut Acted,
    ) {
        let (w, a) = (self.spec.width, self.spec.actions);
        let n = h.len() / w;
        self.norm.resize(n * self.spec.obs_dim, 0.0);
        self.logits.resize(n * a, 0.0);
        out.actions.resize(n, 0);
        out.values.resize(n, 0.0);
        out.actor0.resize(n * w, 0.0);
        normalize_obs(&self.obs_rms, raw_obs, &mut self.norm);
        self.backend.act(
            &self.params,
            &self.norm,
            h,
            &mut self.logits,
            &mut out.values,
            Some(&mut out.actor0),
        );
        for (b, act) in out.actions.iter_mut().enumerate() {
            let lg = &self.logits[b * a..(b + 1) * a];
            *act = match mode {
                ActionMode::Deterministic => {
                    (0..a).fold(0, |best, k| if lg[k] > lg[best] { k } else { best })
                }
                ActionMode::Sample => super::ppo::sample(lg, rng).0,
            };
        }
    }
}

/// What one step of a [`Policy`] produced, per env.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Acted {
    pub actions: Vec<usize>,
    pub values: Vec<f32>,
    /// `envs × width`: the first actor layer's activations (the representation analysis reads them).
    pub actor0: Vec<f32>,
}

/// The update indices the paper analysed, by batch size (§E.1).
pub fn paper_updates(batch: u64) -> Option<[u64; 8]> {
    match batch {
        1600 => Some([0, 50, 100, 150, 300, 600, 1000, 1500]),
        3200 => Some([0, 20, 40, 80, 150, 300, 600, 900]),
        _ => None,
    }
}

/// The paper's analysed checkpoints in env steps, "approximately" as [P] states them (§E.1).
pub const PAPER_STEPS: [u64; 8] = [
    0, 100_000, 200_000, 300_000, 500_000, 1_000_000, 1_500_000, 2_500_000,
];

/// For each requested env step, the saved update `j` nearest to it in the `j · batch` convention
/// (a checkpoint after update `j` is plotted at `j · batch`, §D.5; the earlier one on ties).
pub fn nearest_updates(saved: &[u64], batch: u64, requested: &[u64]) -> Vec<u64> {
    requested
        .iter()
        .map(|&s| {
            saved
                .iter()
                .copied()
                .min_by_key(|&j| ((j * batch).abs_diff(s), j))
                .unwrap_or(0)
        })
        .collect()
}

/// The paper's eight checkpoints of a run: its §E.1 update indices when the run saved them all,
/// else the saved updates nearest to the paper's env steps.
pub fn paper_checkpoints(saved: &[u64], batch: u64) -> Vec<u64> {
    match paper_updates(batch) {
        Some(js) if js.iter().all(|j| saved.contains(j)) => js.to_vec(),
        _ => nearest_updates(saved, batch, &PAPER_STEPS),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_selection_uses_the_j_times_batch_convention() {
        // Saved every 10 updates and at the last (1874) for batch 1600.
        let saved: Vec<u64> = (0..1875).filter(|j| j % 10 == 0 || *j == 1874).collect();
        assert_eq!(
            nearest_updates(&saved, 1600, &PAPER_STEPS),
            vec![0, 60, 120, 190, 310, 620, 940, 1560]
        );
        let direct: Vec<u64> = paper_updates(1600)
            .unwrap()
            .iter()
            .map(|j| j * 1600)
            .collect();
        assert_eq!(
            nearest_updates(&saved, 1600, &direct),
            paper_updates(1600).unwrap().to_vec()
        );
        assert_eq!(nearest_updates(&saved, 1600, &[3_100_000]), vec![1874]);
        assert_eq!(
            paper_checkpoints(&saved, 1600),
            paper_updates(1600).unwrap().to_vec()
        );
        let sparse: Vec<u64> = (0..1875).filter(|j| j % 7 == 0).collect();
        assert_eq!(
            paper_checkpoints(&sparse, 1600),
            nearest_updates(&sparse, 1600, &PAPER_STEPS)
        );
    }
}
