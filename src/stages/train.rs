//! `train`: one agent, recurrent PPO with the condition's auxiliary tasks (REFERENCE_SPEC §D).
//! Params are [`TrainParams`] (defaults = the paper's). Tables: curve, episodes, checkpoints, obs_rms.

use crate::schemas::kind;
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::schemas::train::{Checkpoints, Curve, Episodes, ObsRms};

pub struct Train;

impl Kind for Train {
    type Params = TrainParams;
    const KIND: &'static str = kind::TRAIN;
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

    /// PPO updates of the paper's configuration at the instance's width, on one core, for a third
    /// of a second after a warm-up update: the real kernels (environment, rollout and update) at
    /// this width. Wider than [`WIDEST_CALIBRATED`], one update alone would take seconds, so two
    /// widths are measured and the cost is extrapolated along the exponent between them.
    fn calibrate(params: &TrainParams) -> Result<Calibration, StageError> {
        let width = params.width;
        if width <= WIDEST_CALIBRATED {
            return Ok(Calibration::Measured {
                seconds_per_unit: seconds_per_step(width)?,
                what: format!("PPO updates at width {width}"),
            });
        }
        let (a, b) = (WIDEST_CALIBRATED / 2, WIDEST_CALIBRATED);
        let (sa, sb) = (seconds_per_step(a)?, seconds_per_step(b)?);
        Ok(Calibration::Measured {
            seconds_per_unit: extrapolate(a, sa, b, sb, width),
            what: format!(
                "PPO updates at widths {a} and {b}, extrapolated (cost ∝ width^{:.2})",
                width_exponent(a, sa, b, sb)
            ),
        })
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

/// The widest network whose updates the calibration times directly.
const WIDEST_CALIBRATED: usize = 128;

/// Seconds per env step of the paper's configuration at `width`, timed now on this thread.
fn seconds_per_step(width: usize) -> Result<f64, StageError> {
    let config = TrainParams {
        width,
        ..TrainParams::default()
    }
    .to_config()
    .map_err(|e| StageError::caused_by("the paper's configuration does not form a run", e))?;
    let steps_per_s = crate::agent::ppo::train_rate(config, std::time::Duration::from_millis(300))
        .map_err(|e| StageError::caused_by("the calibration run could not start", e))?;
    Ok(1.0 / steps_per_s)
}

/// The exponent `e` of `cost ∝ width^e` through two measurements, `sa` seconds per step at width
/// `a` and `sb` at width `b`.
fn width_exponent(a: usize, sa: f64, b: usize, sb: f64) -> f64 {
    (sb / sa).ln() / (b as f64 / a as f64).ln()
}

/// Seconds per step at `width` along the exponent measured between widths `a` and `b`.
fn extrapolate(a: usize, sa: f64, b: usize, sb: f64, width: usize) -> f64 {
    sb * (width as f64 / b as f64).powf(width_exponent(a, sa, b, sb))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_width_factor_comes_from_two_measurements() {
        // Four times the width, eight times the cost: exponent 1.5, and so on beyond.
        assert!((width_exponent(64, 1e-5, 256, 8e-5) - 1.5).abs() < 1e-12);
        assert!((extrapolate(64, 1e-5, 256, 8e-5, 1024) - 64e-5).abs() < 1e-15);
        // Between the two widths it interpolates; at either it gives the measurement.
        assert!((extrapolate(64, 1e-5, 256, 8e-5, 64) - 1e-5).abs() < 1e-15);
        assert!(extrapolate(64, 1e-5, 256, 8e-5, 128) > 1e-5);
    }
}
