//! `checkpoint`: selected checkpoints of a `train` instance (§E.1).
//!
//! By default the paper's eight analysed updates for the run's batch size (1600: 0, 50, 100, 150,
//! 300, 600, 1000, 1500; 3200: 0, 20, 40, 80, 150, 300, 600, 900). `updates: [...]` picks update
//! indices directly; `steps: [...]` picks, per requested env step `s`, the saved update `j` minimising
//! `|j · batch − s|` (a checkpoint after update `j` is plotted at `j · batch`, §D.5; earlier on ties).

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::agent::policy::{nearest_updates, paper_checkpoints, paper_updates, PAPER_STEPS};
use crate::params::opt_counts;
use crate::pipeline::stage::Canonical;
use crate::table::ColumnType::{ListF32, ListF64, ListU64, Str, F64, U64};
use crate::table::{Column, Table};

crate::params_struct! {
    /// Which checkpoints of a train instance to keep; neither given = the paper's eight (§E.1).
    #[derive(Default)]
    pub struct CheckpointParams {
        /// Env steps: for each, the saved update j nearest to it in the j · batch convention.
        #[serde(deserialize_with = "opt_counts")]
        pub steps: Option<Vec<u64>>,
        /// Update indices, each of which must have a checkpoint.
        #[serde(deserialize_with = "opt_counts")]
        pub updates: Option<Vec<u64>>,
    }
}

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
        let err = |param: &str, message: &str| {
            Err(ParamError {
                param: param.into(),
                message: message.into(),
                hint: Some(format!("a list of {param}, e.g. [0, 1e5, 2e5]")),
            })
        };
        match (&p.steps, &p.updates) {
            (Some(_), Some(_)) => err("updates", "give either `steps` or `updates`, not both"),
            (Some(v), None) if v.is_empty() => err("steps", "needs at least one step"),
            (None, Some(v)) if v.is_empty() => err("updates", "needs at least one update"),
            _ => Ok(p),
        }
    }

    fn check_inputs(p: &CheckpointParams, inputs: &[(&str, &Canonical)]) -> Result<(), ParamError> {
        check_selection(p, inputs)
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

/// Refuses, for every `train` input, `updates` its run will not save and `steps` beyond its end
/// (its updates × batch env steps): the run's params say both before it runs. Inputs of other kinds
/// (a checkpoint instance's selection) are checked when the stage runs.
pub fn check_selection(
    selection: &CheckpointParams,
    inputs: &[(&str, &Canonical)],
) -> Result<(), ParamError> {
    for (kind, params) in inputs {
        if *kind != <super::train::Train as Kind>::KIND {
            continue;
        }
        let object = (*params).clone().into_iter().collect();
        let Ok(config) = serde_json::from_value::<TrainParams>(serde_json::Value::Object(object))
            .map_err(|_| ())
            .and_then(|t| t.to_config().map_err(|_| ()))
        else {
            // A train instance whose params do not make a run fails on its own.
            continue;
        };
        let (n, batch) = (config.updates() as u64, config.batch() as u64);
        let interval = config.checkpoint_interval as u64;
        let saved = |j: u64| j < n && (j % interval == 0 || j + 1 == n);
        let end = n * batch;
        if let Some(j) = selection.updates.iter().flatten().find(|j| !saved(**j)) {
            let why = if *j >= n {
                format!(
                    "update {j} is beyond the run, which has {n} updates (0 to {})",
                    n.saturating_sub(1)
                )
            } else {
                format!("update {j} has no checkpoint: the run saves every {interval} updates and its last, {}", n - 1)
            };
            return Err(ParamError {
                param: "updates".into(),
                message: why,
                hint: Some(format!("the run saves updates {}", saved_list(n, interval))),
            });
        }
        if let Some(s) = selection.steps.iter().flatten().find(|s| **s > end) {
            return Err(ParamError {
                param: "steps".into(),
                message: format!(
                    "step {s} is beyond the run, which ends at {end} env steps ({n} updates of {batch})"
                ),
                hint: Some(format!("give steps from 0 to {end}, or raise the train stage's total_steps")),
            });
        }
    }
    Ok(())
}

/// The updates a run of `n` updates saves every `interval` (and its last), as text: in full up to
/// eight, else the first three, an ellipsis and the last.
fn saved_list(n: u64, interval: u64) -> String {
    let saved: Vec<u64> = (0..n)
        .step_by(interval as usize)
        .chain((n > 0 && (n - 1) % interval != 0).then(|| n - 1))
        .collect();
    let text = |v: &[u64]| v.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
    if saved.len() <= 8 {
        text(&saved)
    } else {
        format!("{}, …, {}", text(&saved[..3]), saved[saved.len() - 1])
    }
}

/// The saved updates that `params` choose (default: the paper's eight), each with the env step it
/// stands for (the requested one, or `update · batch`).
pub fn select(
    saved: &[u64],
    batch: u64,
    params: &CheckpointParams,
) -> Result<(Vec<u64>, Vec<u64>), String> {
    Ok(match (&params.updates, &params.steps) {
        (Some(values), _) => {
            if let Some(j) = values.iter().find(|j| !saved.contains(j)) {
                return Err(format!(
                    "update {j} has no checkpoint (saved every checkpoint_interval updates and at the last)"
                ));
            }
            (values.iter().map(|j| j * batch).collect(), values.clone())
        }
        (None, Some(values)) => (values.clone(), nearest_updates(saved, batch, values)),
        (None, None) => {
            let js = paper_checkpoints(saved, batch);
            let steps = match paper_updates(batch) {
                Some(paper) if paper.to_vec() == js => js.iter().map(|j| j * batch).collect(),
                _ => PAPER_STEPS.to_vec(),
            };
            (steps, js)
        }
    })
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

#[cfg(test)]
mod tests {
    use super::saved_list;

    #[test]
    fn saved_updates_are_listed_as_the_run_saves_them() {
        assert_eq!(saved_list(20, 10), "0, 10, 19");
        assert_eq!(saved_list(21, 10), "0, 10, 20");
        assert_eq!(saved_list(1, 10), "0");
        assert_eq!(saved_list(100, 10), "0, 10, 20, …, 99");
    }
}
