//! `checkpoint`: selected checkpoints of a `train` instance (§E.1).
//!
//! By default the paper's eight analysed updates for the run's batch size (1600: 0, 50, 100, 150,
//! 300, 600, 1000, 1500; 3200: 0, 20, 40, 80, 150, 300, 600, 900). `updates: [...]` picks update
//! indices directly; `steps: [...]` picks, per requested env step `s`, the saved update `j` minimising
//! `|j · batch − s|` (a checkpoint after update `j` is plotted at `j · batch`, §D.5; earlier on ties).

use super::{
    reject_unknown, Canonical, ParamError, ParamValue, Stage, StageContext, StageError, StageOutput,
};
use crate::table::{Column, Table};

pub struct Checkpoint;

/// The paper's analysed checkpoints in env steps, "approximately" as [P] states them (§E.1).
pub const PAPER_STEPS: [u64; 8] = [
    0, 100_000, 200_000, 300_000, 500_000, 1_000_000, 1_500_000, 2_500_000,
];

/// The update indices the paper analysed, by batch size (§E.1); other batches use [`PAPER_STEPS`].
pub fn paper_updates(batch: u64) -> Option<[u64; 8]> {
    match batch {
        1600 => Some([0, 50, 100, 150, 300, 600, 1000, 1500]),
        3200 => Some([0, 20, 40, 80, 150, 300, 600, 900]),
        _ => None,
    }
}

fn parse_steps(v: &ParamValue) -> Result<Vec<u64>, String> {
    let items: Vec<String> = match v {
        ParamValue::List(items) => items.iter().map(|s| s.text()).collect(),
        ParamValue::Scalar(s) => s.text().split(',').map(|x| x.trim().to_string()).collect(),
    };
    let mut steps = Vec::new();
    for t in items {
        let f: f64 = t
            .replace('_', "")
            .parse()
            .map_err(|_| format!("`{t}` is not a step count"))?;
        if !(f.is_finite() && f >= 0.0 && f.fract() == 0.0) {
            return Err(format!(
                "`{t}` is not a non-negative whole number of env steps"
            ));
        }
        steps.push(f as u64);
    }
    if steps.is_empty() {
        return Err("needs at least one step".into());
    }
    Ok(steps)
}

/// For each requested step, the saved update nearest to it in the `j · batch` convention.
pub fn select(saved: &[u64], batch: u64, requested: &[u64]) -> Vec<u64> {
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

impl Stage for Checkpoint {
    fn kind(&self) -> &'static str {
        "checkpoint"
    }

    fn version(&self) -> u32 {
        1
    }

    fn about(&self) -> &'static str {
        "select the train checkpoints nearest to `steps` (default: the paper's 8 analysed checkpoints)"
    }

    fn input_kinds(&self) -> &'static [&'static str] {
        &["train"]
    }

    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError> {
        reject_unknown(params, &["steps", "updates"], self.kind())?;
        if params.len() > 1 {
            return Err(ParamError {
                param: "updates".into(),
                message: "give either `steps` or `updates`, not both".into(),
                hint: None,
            });
        }
        let (mode, values) = match params.first() {
            None => ("paper".to_string(), String::new()),
            Some((k, v)) => {
                let values = parse_steps(v).map_err(|message| ParamError {
                    param: k.clone(),
                    message,
                    hint: Some(format!("a list of {k}, e.g. [0, 1e5, 2e5]")),
                })?;
                (
                    k.clone(),
                    values
                        .iter()
                        .map(u64::to_string)
                        .collect::<Vec<_>>()
                        .join(","),
                )
            }
        };
        Ok(
            [("select".to_string(), mode), ("values".to_string(), values)]
                .into_iter()
                .collect(),
        )
    }

    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let [input] = ctx.inputs else {
            return Err(StageError(format!(
                "a checkpoint instance reads exactly one train instance, got {}; give the checkpoint stage the same `foreach` as its train stage",
                ctx.inputs.len()
            )));
        };
        let batch: u64 = input
            .params
            .get("batch_size")
            .and_then(|b| b.parse().ok())
            .ok_or_else(|| StageError(format!("{}: no batch_size param", input.id)))?;
        let ck = input.table("checkpoints")?;
        let rms = input.table("obs_rms")?;
        let saved = rms
            .u64s("update")
            .map_err(|e| StageError(e.to_string()))?
            .clone();
        let values: Vec<u64> = ctx.params["values"]
            .split(',')
            .filter_map(|s| s.parse().ok())
            .collect();
        let (requested, chosen) = match ctx.params["select"].as_str() {
            "updates" => {
                if let Some(j) = values.iter().find(|j| !saved.contains(j)) {
                    return Err(StageError(format!(
                        "{}: update {j} has no checkpoint (saved every checkpoint_interval updates and at the last)",
                        input.id
                    )));
                }
                (
                    values.iter().map(|j| j * batch).collect::<Vec<_>>(),
                    values.clone(),
                )
            }
            "steps" => (values.clone(), select(&saved, batch, &values)),
            _ => match paper_updates(batch) {
                Some(js) if js.iter().all(|j| saved.contains(j)) => {
                    (js.iter().map(|j| j * batch).collect(), js.to_vec())
                }
                _ => (PAPER_STEPS.to_vec(), select(&saved, batch, &PAPER_STEPS)),
            },
        };
        let mut requested_col = Vec::new();
        let mut rows = Vec::new();
        let updates = ck.u64s("update").map_err(|e| StageError(e.to_string()))?;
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
            select(&saved, 1600, &PAPER_STEPS),
            vec![0, 60, 120, 190, 310, 620, 940, 1560]
        );
        let direct: Vec<u64> = paper_updates(1600)
            .unwrap()
            .iter()
            .map(|j| j * 1600)
            .collect();
        assert_eq!(
            select(&saved, 1600, &direct),
            paper_updates(1600).unwrap().to_vec()
        );
        assert_eq!(select(&saved, 1600, &[3_100_000]), vec![1874]);
    }
}
