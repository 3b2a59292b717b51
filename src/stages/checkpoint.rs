//! `checkpoint`: selected checkpoints of a `train` instance (§E.1).
//!
//! By default the paper's eight analysed updates for the run's batch size (1600: 0, 50, 100, 150,
//! 300, 600, 1000, 1500; 3200: 0, 20, 40, 80, 150, 300, 600, 900). `updates: [...]` picks update
//! indices directly; `steps: [...]` picks, per requested env step `s`, the saved update `j` minimising
//! `|j · batch − s|` (a checkpoint after update `j` is plotted at `j · batch`, §D.5; earlier on ties).

use super::common::{check_against_inputs, select};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::params::CheckpointSelection;
use crate::pipeline::stage::Canonical;
use crate::schemas::checkpoint::{Selected, SelectedObsRms};
use crate::schemas::kind;
use crate::schemas::train::{Checkpoints, ObsRms};

pub struct Checkpoint;

impl Kind for Checkpoint {
    type Params = CheckpointSelection;
    const KIND: &'static str = kind::CHECKPOINT;
    /// 2: typed params.
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "select the train checkpoints nearest to `steps` (default: the paper's 8 analysed checkpoints)";
    const INPUT_KINDS: &'static [&'static str] = &["train"];

    fn normalize(p: CheckpointSelection) -> Result<CheckpointSelection, ParamError> {
        p.check()?;
        Ok(p)
    }

    fn check_inputs(
        p: &CheckpointSelection,
        inputs: &[(&str, &Canonical)],
    ) -> Result<(), ParamError> {
        check_against_inputs(p, inputs)
    }

    /// An instance costs about 1,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (107 instances: 814 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 1_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Selected::decl(), SelectedObsRms::decl()]
    }

    fn run(
        &self,
        params: &CheckpointSelection,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let [input] = ctx.inputs else {
            return Err(StageError::new(format!(
                "a checkpoint instance reads exactly one train instance, got {}; give the checkpoint stage the same `foreach` as its train stage",
                ctx.inputs.len()
            )));
        };
        let train: TrainParams = input.params_as()?;
        let batch = train
            .to_config()
            .map_err(|e| StageError::caused_by(format!("{}: its params", input.id), e))?
            .batch() as u64;
        let ck_table = input.read::<Checkpoints>()?;
        let rms_table = input.read::<ObsRms>()?;
        let (ck, rms) = (&ck_table.rows, &rms_table.rows);
        let (requested, chosen) = select(&rms.update, batch, params)
            .map_err(|e| StageError::new(format!("{}: {e}", input.id)))?;
        let mut out = Selected::default();
        for (req, j) in requested.iter().zip(&chosen) {
            for (r, u) in ck.update.iter().enumerate() {
                if u == j {
                    out.requested_step.push(*req);
                    out.update.push(ck.update[r]);
                    out.env_steps.push(ck.env_steps[r]);
                    out.param.push(ck.param[r].clone());
                    out.shape.push(ck.shape[r].clone());
                    out.values.push(ck.values[r].clone());
                }
            }
        }
        let mut out_rms = SelectedObsRms::default();
        for (req, j) in requested.iter().zip(&chosen) {
            if let Some(r) = rms.update.iter().position(|u| u == j) {
                out_rms.requested_step.push(*req);
                out_rms.update.push(rms.update[r]);
                out_rms.env_steps.push(rms.env_steps[r]);
                out_rms.mean.push(rms.mean[r].clone());
                out_rms.var.push(rms.var[r].clone());
                out_rms.count.push(rms.count[r]);
            }
        }
        let mut checkpoints = out.into_table();
        checkpoints.metadata = ck_table.metadata;
        let mut obs_rms = out_rms.into_table();
        obs_rms.metadata = rms_table.metadata;
        Ok(StageOutput {
            tables: vec![checkpoints, obs_rms],
            files: vec![],
            ..Default::default()
        })
    }
}
