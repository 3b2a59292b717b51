//! `gradient-cosine`: cosine similarity between an agent's RL gradient and its auxiliary gradient
//! (§H.2, Figs. 11–12), per checkpoint of a `train` or `checkpoint` input.
//!
//! Supervised tasks: per small batch, the aux gradient's cosine with each reference batch's RL
//! gradient, averaged over the references. Reward tasks: per batch, the cosine between the full
//! RL gradient and the "pure bonus" gradient (goal rewards removed), with the goal rewards earned.
//! Defaults reproduce the procedure that made the paper's figures, quirks included (entropy weight
//! 1 in numerical tasks' RL gradient, TP gradients against zero targets); each quirk is one param
//! away from the corrected behaviour.

use crate::schemas::kind;
use crate::schemas::gradient_cosine::{Cosines, RunningMean, Summary};
use super::common::{checkpoints_of, Checkpoints};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::model::HeadKind;
use crate::agent::policy::Policy;
use crate::agent::params::TrainParams;
use crate::agent::ppo::Trainer;
use crate::agent::probe::{probe, ProbeCheckpoint, ProbeOptions, TaskKind};
use crate::agent::BackendKind;
use crate::analysis::gradients::{mean_ci, running_mean};
use crate::aux_tasks::{AuxKind, AuxTask};
use crate::params::{bad, count, opt_count, CheckpointSelection};
use crate::table::Table;

crate::params_struct! {
    /// Which checkpoints, and the procedure's sizes and quirks (§H.2).
    pub struct GradientParams {
        #[flatten]
        pub selection: CheckpointSelection,
        /// Warm-up batches (default: 20 for supervised tasks, 50 for reward tasks; the paper's
        /// text says 5,000 steps in all).
        #[serde(deserialize_with = "opt_count")]
        pub warmup_batches: Option<u64>,
        /// Steps per env of a warm-up batch (default: 128 supervised, 16 reward).
        #[serde(deserialize_with = "opt_count")]
        pub warmup_steps: Option<u64>,
        /// Small batches per checkpoint.
        #[serde(deserialize_with = "count")]
        pub batches: u64,
        /// Steps per env of a small batch (× 100 envs = 1,600 steps).
        #[serde(deserialize_with = "count")]
        pub batch_steps: u64,
        /// Reference batches per checkpoint (supervised tasks).
        #[serde(deserialize_with = "count")]
        pub reference_batches: u64,
        /// Steps per env of a reference batch (× 100 envs = 25,600 steps).
        #[serde(deserialize_with = "count")]
        pub reference_steps: u64,
        /// Entropy weight in the RL gradient of numerical tasks: 1.0 as the original code (a bug
        /// that produced the figures), 0.01 corrected. Categorical and reward tasks use 0.01.
        pub numeric_entropy_weight: f64,
        /// TP targets in the aux gradient: zero (the original script attached none) or true.
        pub tp_targets: String,
        /// Normalised rewards at or above this are goal rewards, removed for the pure-bonus
        /// gradient (reward tasks).
        pub goal_reward: f64,
        /// Normalised rewards at or above this count as goal rewards earned (reward tasks).
        pub count_reward: f64,
        /// Env `r` is seeded `seed + r` (0: the original's envs 0…99); also seeds the sampling.
        pub seed: u64,
    }
}

impl Default for GradientParams {
    fn default() -> Self {
        GradientParams {
            selection: CheckpointSelection::default(),
            warmup_batches: None,
            warmup_steps: None,
            batches: 20,
            batch_steps: 16,
            reference_batches: 3,
            reference_steps: 256,
            numeric_entropy_weight: 1.0,
            tp_targets: "zero".into(),
            goal_reward: 1.0,
            count_reward: 3.0,
            seed: 0,
        }
    }
}

pub struct GradientCosine;

impl Kind for GradientCosine {
    type Params = GradientParams;
    const KIND: &'static str = kind::GRADIENT_COSINE;
    const VERSION: u32 = 1;
    const ABOUT: &'static str =
        "cosine between RL and auxiliary-task gradients (§H.2), per checkpoint";
    const INPUT_KINDS: &'static [&'static str] = &["train", "checkpoint"];

    fn normalize(p: GradientParams) -> Result<GradientParams, ParamError> {
        p.selection.check()?;
        if !["zero", "true"].contains(&p.tp_targets.as_str()) {
            return Err(bad(
                "tp_targets",
                format!("`{}` is not a choice", p.tp_targets),
                "zero (as the original) or true",
            ));
        }
        for (name, v) in [
            ("batches", p.batches),
            ("batch_steps", p.batch_steps),
            ("reference_steps", p.reference_steps),
        ] {
            if v == 0 {
                return Err(bad(name, "must be at least 1".into(), "a positive count"));
            }
        }
        for (name, v, max, what) in [
            ("warmup_batches", p.warmup_batches.unwrap_or(0), 10_000, "batches"),
            ("warmup_steps", p.warmup_steps.unwrap_or(0), 10_000, "steps per env of a batch"),
            ("batches", p.batches, 10_000, "batches"),
            ("batch_steps", p.batch_steps, 10_000, "steps per env of a batch"),
            ("reference_batches", p.reference_batches, 10_000, "batches"),
            ("reference_steps", p.reference_steps, 10_000, "steps per env of a batch"),
        ] {
            crate::params::at_most(name, v, max, what)?;
        }
        if p.warmup_steps == Some(0) {
            return Err(bad(
                "warmup_steps",
                "must be at least 1".into(),
                "a positive count",
            ));
        }
        if !(p.numeric_entropy_weight.is_finite() && p.numeric_entropy_weight >= 0.0) {
            return Err(bad(
                "numeric_entropy_weight",
                format!("{} is not a non-negative weight", p.numeric_entropy_weight),
                "1.0 (original) or 0.01 (corrected)",
            ));
        }
        Ok(p)
    }

    fn seed(p: &GradientParams) -> Option<u64> {
        Some(p.seed)
    }

    fn check_inputs(
        p: &GradientParams,
        inputs: &[(&str, &crate::pipeline::stage::Canonical)],
    ) -> Result<(), ParamError> {
        super::common::check_against_inputs(&p.selection, inputs)
    }

    /// An instance costs about 330,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (36 instances: 332,493 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 330_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Cosines::decl(), Summary::decl(), RunningMean::decl()]
    }

    fn run(&self, p: &GradientParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let [input] = ctx.inputs else {
            return Err(StageError::new(format!(
                "a gradient-cosine instance reads exactly one train or checkpoint instance, got {}; give it the same `foreach` as its input stage",
                ctx.inputs.len()
            )));
        };
        let Checkpoints {
            table: ck,
            obs_rms: rms,
            config,
            updates,
        } = checkpoints_of(input, &p.selection)?;
        let task = ck.meta("param.aux").unwrap_or("none").to_string();
        let kind = task_kind(config.aux_tasks()).ok_or_else(|| {
            StageError::new(format!(
                "{}: a control agent (aux `{task}`) has no auxiliary gradient; give gradient-cosine agents trained with an auxiliary task",
                input.id
            ))
        })?;
        let heads = config.model_spec().aux_heads;
        let all_numeric = heads.iter().all(|h| h.kind == HeadKind::Numeric);
        let entropy_weight = match kind {
            TaskKind::Supervised if all_numeric => p.numeric_entropy_weight as f32,
            _ => 0.01,
        };
        let zero_targets: Vec<usize> = if p.tp_targets == "zero" {
            heads
                .iter()
                .enumerate()
                .filter(|(_, h)| h.task == AuxTask::TerminalPrediction)
                .map(|(k, _)| k)
                .collect()
        } else {
            Vec::new()
        };
        let (warm_batches, warm_steps) = match kind {
            TaskKind::Supervised => (20, 128),
            TaskKind::Reward => (50, 16),
        };
        let options = ProbeOptions {
            warmup_batches: p.warmup_batches.unwrap_or(warm_batches) as usize,
            warmup_steps: p.warmup_steps.unwrap_or(warm_steps) as usize,
            batches: p.batches as usize,
            batch_steps: p.batch_steps as usize,
            reference_batches: p.reference_batches as usize,
            reference_steps: p.reference_steps as usize,
            entropy_weight,
            zero_targets,
            goal_reward: p.goal_reward as f32,
            count_reward: p.count_reward as f32,
        };
        let policies: Vec<Policy> = updates
            .iter()
            .map(|&u| {
                Policy::from_rows(&ck.rows, &rms.rows, u, BackendKind::Native)
                    .map_err(|e| StageError::caused_by(format!("{}: update {u}", input.id), e))
            })
            .collect::<Result<_, _>>()?;
        let params = TrainParams {
            seed: u32::try_from(p.seed)
                .map_err(|_| StageError::new(format!("param `seed`: {} is too large", p.seed)))?,
            backend: BackendKind::Native,
            ..config.params().clone()
        };
        let config = params
            .to_config()
            .map_err(|e| StageError::caused_by(format!("{}: its train params", input.id), e))?;
        let mut trainer = Trainer::new(config)
            .map_err(|e| StageError::caused_by(format!("{}: its train params", input.id), e))?;
        let checkpoints: Vec<ProbeCheckpoint> = policies
            .iter()
            .map(|pol| ProbeCheckpoint {
                params: &pol.params,
                obs_rms: &pol.obs_rms,
            })
            .collect();
        let total = checkpoints.len() as u64;
        let progress = &mut ctx.progress;
        let rows = probe(&mut trainer, &checkpoints, kind, &options, &mut |c| {
            progress.advance(c as u64 + 1, total, &format!("update {}", updates[c]));
        });
        Ok(StageOutput {
            tables: tables(&rows, &policies, &task)
                .into_iter()
                .map(|mut t| {
                    t.metadata.extend(ck.metadata.iter().cloned());
                    t.with_meta("gradient.entropy_weight", entropy_weight.to_string())
                        .with_meta("gradient.tp_targets", p.tp_targets.clone())
                })
                .collect(),
            files: vec![],
            ..Default::default()
        })
    }
}

/// Reward tasks if any task shapes the reward; supervised if there are heads; None for control.
fn task_kind(tasks: &[AuxTask]) -> Option<TaskKind> {
    if tasks.iter().any(|t| t.kind() == AuxKind::Reward) {
        Some(TaskKind::Reward)
    } else if tasks.is_empty() {
        None
    } else {
        Some(TaskKind::Supervised)
    }
}

fn tables(
    rows: &[crate::agent::probe::BatchCosine],
    policies: &[Policy],
    task: &str,
) -> Vec<Table> {
    let at = |c: usize| (policies[c].update, policies[c].env_steps);
    let cosines = Cosines {
        update: rows.iter().map(|r| at(r.checkpoint).0).collect(),
        env_steps: rows.iter().map(|r| at(r.checkpoint).1).collect(),
        task: vec![task.to_string(); rows.len()],
        batch: rows.iter().map(|r| r.batch as i64).collect(),
        goal_rewards: rows
            .iter()
            .map(|r| r.goal_rewards.map(|g| g as i64))
            .collect(),
        cosine: rows.iter().map(|r| r.cosine).collect(),
    };
    let mut summary = Summary::default();
    let mut add = |at: Option<(u64, u64)>, v: Vec<f64>| {
        let (m, lo, hi) = mean_ci(&v, 0.95);
        summary.task.push(task.to_string());
        summary.update.push(at.map(|a| a.0 as i64));
        summary.env_steps.push(at.map(|a| a.1 as i64));
        summary.n.push(v.len() as u64);
        summary.mean.push(m);
        summary.ci_low.push(lo);
        summary.ci_high.push(hi);
    };
    for c in 0..policies.len() {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.checkpoint == c)
            .map(|r| r.cosine)
            .collect();
        add(Some(at(c)), v);
    }
    add(None, rows.iter().map(|r| r.cosine).collect());
    let points: Vec<(u64, f64)> = rows
        .iter()
        .filter_map(|r| Some((r.goal_rewards?, r.cosine)))
        .collect();
    let run = running_mean(&points, 0.3);
    let running = RunningMean {
        task: vec![task.to_string(); run.len()],
        goal_rewards: run.iter().map(|r| r.0 as i64).collect(),
        batches: run.iter().map(|r| r.1 as u64).collect(),
        mean_cosine: run.iter().map(|r| r.2).collect(),
        running_mean: run.iter().map(|r| r.3).collect(),
    };
    vec![
        cosines.into_table(),
        summary.into_table(),
        running.into_table(),
    ]
}
