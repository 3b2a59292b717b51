//! `strategy-model`: the strategy classifiers fitted on a labelled set (docs/strategies.md).
//!
//! Both methods are fitted on the labelled set's training two thirds and scored on its held-out
//! third (`evaluation`), then refitted on every labelled episode (`fit_on: all`, the default) or kept
//! as fitted on the training part (`fit_on: training`) for the `rules` and `forest` tables that
//! `classify` applies. The labelled set is the one built into mwm-pipe
//! (data/reference/labels/) unless `labels` names a folder; its contents' digest is part of the key.

use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::classify::{LabelledSet, SHIPPED_EPISODES, SHIPPED_LABELS};
use crate::analysis::forest::ForestParams;
use crate::analysis::model::{evaluate, Method, Model};
use crate::analysis::strategy::{features, Rules, Strategy};
use crate::params::count;
use crate::schemas::kind;
use crate::schemas::strategy_model::{Evaluation, ForestNodes, RulesTable};
use crate::table::Table;

crate::params_struct! {
    /// Which labelled set, and how to fit.
    pub struct ModelParams {
        /// `shipped` (data/reference/labels/, built into mwm-pipe) or a folder holding
        /// episodes.parquet and labels.csv (from `tool label-sheets` / `tool label-merge`).
        pub labels: String,
        /// BLAKE3 of the labelled set's files, filled in by mwm-pipe (leave unset).
        pub labels_digest: Option<String>,
        /// all (deployed models see every label) or training (the held-out third stays unseen).
        pub fit_on: String,
        /// Trees of the forest.
        #[serde(deserialize_with = "count")]
        pub trees: u64,
        /// Deepest split of a tree.
        #[serde(deserialize_with = "count")]
        pub max_depth: u64,
        /// Seed of the forest's bootstrap samples and feature choices.
        pub seed: u64,
    }
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            labels: "shipped".into(),
            labels_digest: None,
            fit_on: "all".into(),
            trees: 200,
            max_depth: 12,
            seed: 0,
        }
    }
}

impl ModelParams {
    fn forest(&self) -> ForestParams {
        ForestParams {
            trees: self.trees as usize,
            max_depth: self.max_depth as usize,
            seed: self.seed,
            ..ForestParams::default()
        }
    }

    fn set(&self) -> Result<LabelledSet, String> {
        if self.labels == "shipped" {
            LabelledSet::shipped()
        } else {
            crate::readers::read_labelled_set(std::path::Path::new(&self.labels))
        }
        .map_err(|e| e.to_string())
    }
}

pub struct StrategyModel;

/// The confusion-matrix cells in row order (truth-major), as a list column.
fn cells(c: &crate::analysis::classify::Confusion) -> Vec<u64> {
    c.counts.iter().flatten().map(|&n| n as u64).collect()
}

impl Kind for StrategyModel {
    type Params = ModelParams;
    const KIND: &'static str = kind::STRATEGY_MODEL;
    /// 2: the forest on 40 features (the first run's, docs/strategies.md), its table's metadata with
    /// each class's share of the fitting set (`forest.class_shares`), its evaluation with the
    /// balanced call (probabilities divided by those shares).
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "fit the strategy classifiers (tuned §G.4 rules, random forest) on a labelled set, with held-out scores";

    fn normalize(mut p: ModelParams) -> Result<ModelParams, ParamError> {
        let bad = |param: &str, message: String, hint: &str| ParamError {
            param: param.into(),
            message,
            hint: Some(hint.into()),
        };
        if !["all", "training"].contains(&p.fit_on.as_str()) {
            return Err(bad("fit_on", format!("`{}`", p.fit_on), "all or training"));
        }
        if p.trees == 0 {
            return Err(bad("trees", "needs at least one tree".into(), "e.g. 200"));
        }
        crate::params::at_most("trees", p.trees, 10_000, "trees a forest may have")?;
        crate::params::at_most("max_depth", p.max_depth, 64, "levels a tree may have")?;
        let mut h = blake3::Hasher::new();
        if p.labels == "shipped" {
            h.update(SHIPPED_EPISODES);
            h.update(SHIPPED_LABELS.as_bytes());
        } else {
            for name in ["episodes.parquet", "labels.csv"] {
                let path = std::path::Path::new(&p.labels).join(name);
                let bytes = std::fs::read(&path).map_err(|e| {
                    bad(
                        "labels",
                        format!("cannot read {}: {e}", path.display()),
                        "`shipped`, or a folder with episodes.parquet and labels.csv",
                    )
                })?;
                h.update(&bytes);
            }
        }
        p.labels_digest = Some(h.finalize().to_hex().to_string());
        Ok(p)
    }

    fn seed(p: &ModelParams) -> Option<u64> {
        Some(p.seed)
    }

    /// An instance costs about 75,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (1 instance: 76,262 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 75_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Evaluation::decl(), RulesTable::decl(), ForestNodes::decl()]
    }

    fn run(&self, params: &ModelParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let set = params
            .set()
            .map_err(|e| StageError::new(format!("param `labels`: {e}")))?;
        ctx.progress.advance(0, 2, "held-out evaluation");
        let forest_params = params.forest();
        let evals = evaluate(&set, &forest_params)
            .map_err(|e| StageError::caused_by("fitting on the labelled set", e))?;
        let mut ev = Evaluation::default();
        for e in &evals {
            for (name, c) in [("held_out", &e.held_out), ("training", &e.training)] {
                ev.method.push(e.method.name().to_string());
                ev.split.push(name.to_string());
                ev.episodes.push(c.total() as u64);
                ev.accuracy.push(c.accuracy());
                ev.spatial_accuracy.push(c.spatial_accuracy());
                ev.confusion.push(cells(c));
            }
        }
        ctx.progress.advance(1, 2, "fitting the deployed models");
        let keep: Vec<usize> = (0..set.episodes.len())
            .filter(|&k| params.fit_on == "all" || !set.held_out[k])
            .collect();
        let fs: Vec<_> = keep.iter().map(|&k| features(&set.episodes[k])).collect();
        let ls: Vec<Strategy> = keep.iter().map(|&k| set.labels[k]).collect();
        let fit = |m| {
            Model::fit(m, &fs, &ls, &forest_params)
                .map_err(|e| StageError::caused_by("fitting on the labelled set", e))
        };
        let Model::Rules(rules) = fit(Method::Rules)? else {
            return Err(StageError::new("rules fitting returned another model"));
        };
        let Model::Forest(forest) = fit(Method::Forest)? else {
            return Err(StageError::new("forest fitting returned another model"));
        };
        let meta = |t: Table| {
            t.with_meta("labels", params.labels.clone())
                .with_meta("labelled_episodes", set.episodes.len().to_string())
                .with_meta("fit_on", params.fit_on.clone())
        };
        Ok(StageOutput {
            tables: vec![
                meta(ev.into_table()),
                meta(rules_table(&rules)),
                meta(forest.to_table(ForestNodes::NAME)),
            ],
            files: vec![],
            ..Default::default()
        })
    }
}

/// The tuned thresholds, one row each.
pub fn rules_table(r: &Rules) -> Table {
    let (threshold, value) = r
        .named()
        .into_iter()
        .map(|(n, v)| (n.to_string(), v))
        .unzip();
    RulesTable { threshold, value }.into_table()
}
