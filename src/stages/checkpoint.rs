//! `checkpoint`: selected checkpoints of a `train` instance (§E.1).
//!
//! By default the paper's eight analysed updates for the run's batch size (1600: 0, 50, 100, 150,
//! 300, 600, 1000, 1500; 3200: 0, 20, 40, 80, 150, 300, 600, 900). `updates: [...]` picks update
//! indices directly; `steps: [...]` picks, per requested env step `s`, the saved update `j` minimising
//! `|j · batch − s|` (a checkpoint after update `j` is plotted at `j · batch`, §D.5; earlier on ties).

use super::common::{check_selection, select, CheckpointParams};
use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::table::ColumnType::{ListF32, ListF64, ListU64, Str, F64, U64};
use crate::table::{Column, Table};

pub struct Checkpoint;

impl Kind for Checkpoint {
    type Params = CheckpointParams;
    const KIND: &'static str = "checkpoint";
    /// 2: typed params.
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "select the train checkpoints nearest to `steps` (default: the paper's 8 analysed checkpoints)";
    const INPUT_KINDS: &'static [&'static str] = &["train"];

    fn normalize(p: CheckpointParams) -> Result<CheckpointParams, ParamError> {
        check_selection(&p)?;
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![
            TableDecl::new(
                "checkpoints",
                &[
                    ("requested_step", U64),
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
                    ("requested_step", U64),
                    ("update", U64),
                    ("env_steps", U64),
                    ("mean", ListF64),
                    ("var", ListF64),
                    ("count", F64),
                ],
            ),
        ]
    }

    fn run(
        &self,
        params: &CheckpointParams,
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
        let ck = input.table("checkpoints")?;
        let rms = input.table("obs_rms")?;
        let saved = rms
            .u64s("update")
            .map_err(|e| StageError::caused_by(format!("{}: obs_rms", input.id), e))?
            .clone();
        let (requested, chosen) = select(&saved, batch, params)
            .map_err(|e| StageError::new(format!("{}: {e}", input.id)))?;
        let mut requested_col = Vec::new();
        let mut rows = Vec::new();
        let updates = ck
            .u64s("update")
            .map_err(|e| StageError::caused_by(format!("{}: checkpoints", input.id), e))?;
        for (req, j) in requested.iter().zip(&chosen) {
            for (r, u) in updates.iter().enumerate() {
                if u == j {
                    rows.push(r);
                    requested_col.push(*req);
                }
            }
        }
        let pick = |t: &Table, rows: &[usize], name: &str| -> Result<Table, StageError> {
            let mut out = Table::new(name);
            out.metadata = t.metadata.clone();
            for (col_name, col) in &t.columns {
                out.columns.push((col_name.clone(), take(col, rows)));
            }
            Ok(out)
        };
        let mut checkpoints = pick(&ck, &rows, "checkpoints")?;
        checkpoints
            .columns
            .insert(0, ("requested_step".into(), Column::U64(requested_col)));
        let rms_rows: Vec<usize> = chosen
            .iter()
            .filter_map(|j| saved.iter().position(|u| u == j))
            .collect();
        let mut obs_rms = pick(&rms, &rms_rows, "obs_rms")?;
        obs_rms
            .columns
            .insert(0, ("requested_step".into(), Column::U64(requested.clone())));
        Ok(StageOutput {
            tables: vec![checkpoints, obs_rms],
            files: vec![],
            ..Default::default()
        })
    }
}

/// Rows `rows` of a column, in that order.
fn take(c: &Column, rows: &[usize]) -> Column {
    fn t<T: Clone>(v: &[T], rows: &[usize]) -> Vec<T> {
        rows.iter().map(|&r| v[r].clone()).collect()
    }
    match c {
        Column::U32(v) => Column::U32(t(v, rows)),
        Column::U64(v) => Column::U64(t(v, rows)),
        Column::I64(v) => Column::I64(t(v, rows)),
        Column::F32(v) => Column::F32(t(v, rows)),
        Column::F64(v) => Column::F64(t(v, rows)),
        Column::Bool(v) => Column::Bool(t(v, rows)),
        Column::Str(v) => Column::Str(t(v, rows)),
        Column::ListF32(v) => Column::ListF32(t(v, rows)),
        Column::ListF64(v) => Column::ListF64(t(v, rows)),
        Column::ListU64(v) => Column::ListU64(t(v, rows)),
        Column::OptI64(v) => Column::OptI64(t(v, rows)),
        Column::OptF64(v) => Column::OptF64(t(v, rows)),
    }
}
