//! `train`: one agent, recurrent PPO with the condition's auxiliary tasks (REFERENCE_SPEC §D).
//! Params are [`TrainParams`] (defaults = the paper's). Tables: curve, episodes, checkpoints, obs_rms.

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::table::ColumnType::{Bool, ListF32, ListF64, ListU64, Str, F64, U32, U64};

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
            TableDecl::new(
                "curve",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("episodes", U64),
                    ("mean_episode_length", F64),
                    ("success_rate", F64),
                    ("policy_loss", F64),
                    ("value_loss", F64),
                    ("entropy", F64),
                    ("aux_loss", F64),
                    ("approx_kl", F64),
                    ("clip_fraction", F64),
                    ("grad_norm", F64),
                ],
            ),
            TableDecl::new(
                "episodes",
                &[
                    ("env_step", U64),
                    ("length", U32),
                    ("return", F64),
                    ("success", Bool),
                ],
            ),
            TableDecl::new(
                "checkpoints",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("param", Str),
                    ("shape", ListU64),
                    ("values", ListF32),
                ],
            ),
            TableDecl::new(
                "obs_rms",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("mean", ListF64),
                    ("var", ListF64),
                    ("count", F64),
                ],
            ),
        ]
    }

    fn run(&self, params: &TrainParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let config = params
            .to_config()
            .map_err(|e| StageError::caused_by("the training parameters do not form a run", e))?;
        // Snapshots in the work folder let a killed run continue where it stopped.
        let run = crate::agent::run::train_resumable(
            &config,
            Some(&ctx.work_dir),
            ctx.snapshot_every,
            ctx.progress,
        )
        .map_err(|e| StageError::caused_by("training could not start", e))?;
        Ok(StageOutput {
            tables: vec![run.curve, run.episodes, run.checkpoints, run.obs_rms],
            files: vec![],
            ..Default::default()
        })
    }
}
