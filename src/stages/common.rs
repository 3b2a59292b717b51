//! What several stage kinds share, so that no kind imports another: the checkpoint selection
//! (`steps` / `updates`, §E.1) and reading a train or checkpoint input's saved policies, and
//! loading a `strategy-model` instance's classifier.

use super::{InputInstance, ParamError, StageError};
use crate::agent::params::PpoConfig;
use crate::agent::params::TrainParams;
use crate::agent::policy::{nearest_updates, paper_checkpoints, paper_updates, PAPER_STEPS};
use crate::analysis::forest::Forest;
use crate::analysis::model::{Method, Model};
use crate::analysis::strategy::Rules;
use crate::params::CheckpointSelection;
use crate::pipeline::stage::{Canonical, Read};
use crate::schemas::strategy_model::{ForestNodes, RulesTable};
use crate::schemas::{kind, train};

/// The saved updates that `params` choose (default: the paper's eight), each with the env step it
/// stands for (the requested one, or `update · batch`).
pub fn select(
    saved: &[u64],
    batch: u64,
    params: &CheckpointSelection,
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

/// Refuses, for every `train` input, `updates` its run will not save and `steps` beyond its end
/// (its updates × batch env steps): the run's params say both before it runs. Inputs of other kinds
/// (a checkpoint instance's selection) are checked when the stage runs.
pub fn check_against_inputs(
    selection: &CheckpointSelection,
    inputs: &[(&str, &Canonical)],
) -> Result<(), ParamError> {
    for (input_kind, params) in inputs {
        if *input_kind != kind::TRAIN {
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
        let interval = config.params().checkpoint_interval as u64;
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

/// The train params a checkpoint table was made with, from its metadata (`param.*`).
pub fn train_params_of(metadata: &[(String, String)]) -> Result<TrainParams, String> {
    let pairs: Vec<(String, String)> = metadata
        .iter()
        .filter_map(|(k, v)| Some((k.strip_prefix("param.")?.to_string(), v.clone())))
        .collect();
    if pairs.is_empty() {
        return Err("has no `param.*` metadata (not written by a train stage)".into());
    }
    TrainParams::from_pairs(&pairs)
        .map_err(|e| format!("its `param.*` metadata: `{}`: {}", e.param, e.message))
}

/// A train or checkpoint input's saved policies, and the updates a stage analyses.
pub struct Checkpoints {
    pub table: Read<train::Checkpoints>,
    pub obs_rms: Read<train::ObsRms>,
    /// The run's training configuration (from the tables' `param.*` metadata).
    pub config: PpoConfig,
    pub updates: Vec<u64>,
}

/// Reads `input`'s checkpoints and picks the updates of `selection`: every checkpoint of a
/// checkpoint input unless `steps`/`updates` say otherwise, the paper's eight (§E.1) of a train
/// input.
pub fn checkpoints_of(
    input: &InputInstance,
    selection: &CheckpointSelection,
) -> Result<Checkpoints, StageError> {
    let ck = input.read::<train::Checkpoints>()?;
    let rms = input.read::<train::ObsRms>()?;
    let train = train_params_of(&ck.metadata)
        .map_err(|e| StageError::new(format!("{}: checkpoints {e}", input.id)))?;
    let config = train
        .to_config()
        .map_err(|e| StageError::caused_by(format!("{}: its train params", input.id), e))?;
    let saved = rms.rows.update.clone();
    let updates = if input.kind == kind::CHECKPOINT
        && selection.steps.is_none()
        && selection.updates.is_none()
    {
        let mut all = saved.clone();
        all.dedup();
        all
    } else {
        select(&saved, config.batch() as u64, selection)
            .map_err(|e| StageError::new(format!("{}: {e}", input.id)))?
            .1
    };
    Ok(Checkpoints {
        table: ck,
        obs_rms: rms,
        config,
        updates,
    })
}

/// Thresholds from a `rules` table (names must all be known; missing ones keep §G.4's values).
fn rules_of(rules: &RulesTable) -> Result<Rules, String> {
    let pairs: Vec<(&str, f64)> = rules
        .threshold
        .iter()
        .map(String::as_str)
        .zip(rules.value.iter().copied())
        .collect();
    Rules::from_named(&pairs)
}

/// The deployed model of `method` from its table of a strategy-model input (`rules` or `forest`).
/// The forest is read whole, its metadata included: `Forest::from_table` reads the nodes through
/// their contract and checks every one.
pub fn load_model(method: Method, input: &InputInstance) -> Result<Model, StageError> {
    let model = match method {
        Method::Rules => rules_of(&input.read::<RulesTable>()?.rows).map(Model::Rules),
        Method::Forest => Forest::from_table(&input.read_table::<ForestNodes>()?)
            .map(Model::Forest)
            .map_err(|e| e.to_string()),
    };
    model.map_err(|e| StageError::new(format!("{}: {e}", input.id)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance(dir: &std::path::Path, kind: &'static str, id: &str) -> InputInstance {
        InputInstance {
            stage: "upstream".into(),
            kind,
            id: id.into(),
            cell: vec![],
            params: Canonical::new(),
            key: "key".into(),
            dir: dir.to_path_buf(),
        }
    }

    fn error<T>(r: Result<T, StageError>) -> String {
        match r {
            Ok(_) => panic!("read without an error"),
            Err(e) => e.chain(),
        }
    }

    #[test]
    fn a_missing_table_or_column_is_an_error_naming_the_instance_the_table_and_the_column() {
        let dir = tempfile::tempdir().unwrap();
        let ck = instance(dir.path(), kind::CHECKPOINT, "checkpoints[seed=0]");
        let selection = CheckpointSelection::default();
        let e = error(checkpoints_of(&ck, &selection));
        assert!(
            e.starts_with("checkpoints[seed=0]: table checkpoints: "),
            "{e}"
        );
        let mut t = train::Checkpoints::default().into_table();
        t.columns.retain(|(n, _)| n != "values");
        t.write_parquet(&dir.path().join("checkpoints.parquet"))
            .unwrap();
        let e = error(checkpoints_of(&ck, &selection));
        assert!(
            e.starts_with("checkpoints[seed=0]: table checkpoints: ")
                && e.ends_with("column `values` is missing"),
            "{e}"
        );

        let model = instance(dir.path(), kind::STRATEGY_MODEL, "model");
        let e = error(load_model(Method::Forest, &model));
        assert!(e.starts_with("model: table forest: "), "{e}");
        let mut t = RulesTable::default().into_table();
        t.columns.retain(|(n, _)| n != "value");
        t.write_parquet(&dir.path().join("rules.parquet")).unwrap();
        let e = error(load_model(Method::Rules, &model));
        assert!(
            e.starts_with("model: table rules: ") && e.ends_with("column `value` is missing"),
            "{e}"
        );
        // A table asked of a kind that does not write it names both.
        let e = error(load_model(Method::Rules, &ck));
        assert!(
            e.contains("a `checkpoint` instance writes no `rules` table"),
            "{e}"
        );
    }

    #[test]
    fn saved_updates_are_listed_as_the_run_saves_them() {
        assert_eq!(saved_list(20, 10), "0, 10, 19");
        assert_eq!(saved_list(21, 10), "0, 10, 20");
        assert_eq!(saved_list(1, 10), "0");
        assert_eq!(saved_list(100, 10), "0, 10, 20, …, 99");
    }
}
