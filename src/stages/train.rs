//! `train`: one agent, recurrent PPO with the condition's auxiliary tasks (REFERENCE_SPEC §D).
//! Params are [`TrainParams`] (defaults = the paper's). Tables: curve, episodes, checkpoints, obs_rms.

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::agent::run::{Checkpoints, Curve, Episodes, ObsRms};

pub struct Train;

impl Kind for Train {
    type Params = TrainParams;
    const KIND: &'static str = "train";
    /// 2: Adam's `1 − β` coefficients as PyTorch rounds them and the reference's approx-KL estimator
    /// (found by replaying the reference's own updates); typed params.
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "train one PPO agent (params: the paper's hyper-parameters, e.g. variant, aux, seed, batch_size, total_steps)";

    fn normalize(params: TrainParams) -> Result<TrainParams, ParamError> {
        params.canonical().map_err(|e| ParamError {
            param: e.field.to_string(),
            message: e.message,
            hint: None,
        })
    }

    fn seed(params: &TrainParams) -> Option<u64> {
        Some(u64::from(params.seed))
    }

    /// Env steps, per network width (a step's cost grows with the width; the env's does not).
    fn work(params: &TrainParams) -> (String, f64) {
        (format!("width {}", params.width), params.total_steps as f64)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![
            Curve::decl(),
            Episodes::decl(),
            Checkpoints::decl(),
            ObsRms::decl(),
        ]
    }

    fn run(&self, params: &TrainParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let config = params
            .to_config()
            .map_err(|e| StageError::caused_by("the training parameters do not form a run", e))?;
        let mut board = ctx.tensorboard.as_deref().map(Board::open);
        // Snapshots in the work folder let a killed run continue where it stopped.
        let run = crate::agent::run::train_watched(
            &config,
            Some(&ctx.work_dir),
            ctx.snapshot_every,
            ctx.progress,
            &mut |agent| {
                if let Some(b) = &mut board {
                    b.log(agent);
                }
            },
        )
        .map_err(|e| StageError::caused_by("training could not start", e))?;
        if let Some(Board::Failed(why)) = board {
            ctx.progress.warn(&why);
        }
        Ok(StageOutput {
            tables: vec![run.curve, run.episodes, run.checkpoints, run.obs_rms],
            files: vec![],
            ..Default::default()
        })
    }
}

/// Live TensorBoard scalars of one training instance, as the original code logged them. Writing
/// is best effort: a failure stops the logging, is reported once, and never fails the instance.
enum Board {
    Open {
        writer: crate::tensorboard::EventWriter,
        episodes: usize,
    },
    Failed(String),
}

impl Board {
    fn open(dir: &std::path::Path) -> Board {
        match crate::tensorboard::EventWriter::create(dir) {
            Ok(writer) => Board::Open {
                writer,
                episodes: 0,
            },
            Err(e) => Board::Failed(format!("TensorBoard files in {}: {e}", dir.display())),
        }
    }

    fn log(&mut self, agent: &crate::agent::run::AgentRun) {
        let Board::Open { writer, episodes } = self else {
            return;
        };
        let mut write = || -> std::io::Result<()> {
            for (step, length, ret) in agent.episodes_from(*episodes) {
                writer.scalar("charts/episodic_length", step, f64::from(length))?;
                writer.scalar("charts/episodic_return", step, ret)?;
            }
            if let Some(u) = agent.last_update() {
                for (tag, v) in [
                    ("losses/value_loss", u.value_loss),
                    ("losses/policy_loss", u.policy_loss),
                    ("losses/auxiliary_loss", u.aux_loss),
                    ("losses/entropy", u.entropy),
                    ("losses/approx_kl", u.approx_kl),
                    ("losses/clipfrac", u.clip_fraction),
                ] {
                    writer.scalar(tag, u.env_steps, v)?;
                }
            }
            writer.flush()
        };
        match write() {
            Ok(()) => *episodes = agent.episode_count(),
            Err(e) => *self = Board::Failed(format!("TensorBoard files: {e}; logging stopped")),
        }
    }
}
