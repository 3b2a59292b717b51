//! `train`: one agent, recurrent PPO with the condition's auxiliary tasks (REFERENCE_SPEC §D).
//! Params are [`PpoConfig`]'s (defaults = the paper's). Tables: curve, episodes, checkpoints, obs_rms.

use super::{Canonical, ParamError, ParamValue, Stage, StageContext, StageError, StageOutput};
use crate::agent::ppo::PpoConfig;

pub struct Train;

/// Rebuilds the training configuration from resolved params.
pub fn config_from(params: &Canonical) -> Result<PpoConfig, StageError> {
    let mut c = PpoConfig::default();
    for key in PpoConfig::KEYS {
        if let Some(v) = params.get(key) {
            c.set(key, v).map_err(|e| StageError(e.to_string()))?;
        }
    }
    Ok(c)
}

impl Stage for Train {
    fn kind(&self) -> &'static str {
        "train"
    }

    /// 2: Adam's `1 − β` coefficients as PyTorch rounds them and the reference's approx-KL estimator
    /// (found by replaying the reference's own updates).
    fn version(&self) -> u32 {
        2
    }

    fn about(&self) -> &'static str {
        "train one PPO agent (params: the paper's hyper-parameters, e.g. variant, aux, seed, batch_size, total_steps)"
    }

    fn input_kinds(&self) -> &'static [&'static str] {
        &[]
    }

    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError> {
        let mut c = PpoConfig::default();
        let mut ordered: Vec<&(String, ParamValue)> = params.iter().collect();
        ordered.sort_by_key(|(k, _)| PpoConfig::set_order(k));
        for (k, v) in ordered {
            c.set(k, &v.text()).map_err(|e| {
                let unknown = e.field == "set";
                ParamError {
                    param: k.clone(),
                    message: if unknown {
                        "unknown parameter of stage kind `train`".to_string()
                    } else {
                        e.message
                    },
                    hint: unknown
                        .then(|| format!("known parameters: {}", PpoConfig::KEYS.join(", "))),
                }
            })?;
        }
        c.validate().map_err(|e| ParamError {
            param: e.field.to_string(),
            message: e.message,
            hint: None,
        })?;
        Ok(c.to_pairs().into_iter().collect())
    }

    fn seed(&self, params: &Canonical) -> Option<String> {
        params.get("seed").cloned()
    }

    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let config = config_from(ctx.params)?;
        // Snapshots in the work folder let a killed run continue where it stopped.
        let run = crate::agent::run::train_resumable(
            &config,
            Some(&ctx.work_dir),
            ctx.snapshot_every,
            ctx.progress,
        )
        .map_err(|e| StageError(e.to_string()))?;
        Ok(StageOutput {
            tables: vec![run.curve, run.episodes, run.checkpoints, run.obs_rms],
            files: vec![],
        })
    }
}
