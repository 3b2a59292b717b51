//! `classify`: the navigation strategy of every evaluation episode (§G), from `rollout-collect`
//! inputs with the model of a `strategy-model` input.
//!
//! Tables: `labels` (one row per checkpoint and episode: class, spatial, confidence, per-class
//! scores and the features that decided it), `features` (every trajectory feature), `fractions`
//! (per checkpoint, the share of episodes of each class: the paper's stacked plots), and `examples`
//! (per class, the poses of its most confident episode: the paper's Fig. 3).

use super::common::load_model;
use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::model::Method;
use crate::analysis::strategy::{Strategy, FEATURE_NAMES, N_FEATURES};
use crate::analysis::trajectory::{read_episodes, Schema};
use crate::table::ColumnType::{Bool, ListF64, Str, F64, I64, U64};
use crate::table::{Column, ColumnType, Table};
use std::collections::BTreeMap;

crate::params_struct! {
    /// How to classify.
    pub struct ClassifyParams {
        /// forest (the default: higher held-out accuracy, docs/strategies.md) or rules (§G.4's
        /// decision list with tuned thresholds).
        pub method: String,
    }
}

impl Default for ClassifyParams {
    fn default() -> Self {
        ClassifyParams {
            method: Method::Forest.name().into(),
        }
    }
}

pub struct Classify;

impl Kind for Classify {
    type Params = ClassifyParams;
    const KIND: &'static str = "classify";
    const VERSION: u32 = 1;
    const ABOUT: &'static str =
        "navigation strategy of every evaluation episode (direct, indirect, corner test, circling, stuck)";
    const INPUT_KINDS: &'static [&'static str] = &["rollout-collect", "strategy-model"];

    fn normalize(p: ClassifyParams) -> Result<ClassifyParams, ParamError> {
        p.method.parse::<Method>().map_err(|e| ParamError {
            param: "method".into(),
            message: e,
            hint: Some("forest or rules".into()),
        })?;
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        let mut feature_cols: Vec<(&'static str, ColumnType)> =
            vec![("update", U64), ("episode", I64)];
        feature_cols.extend(FEATURE_NAMES.iter().map(|n| (*n, F64)));
        vec![
            TableDecl::new(
                "labels",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("episode", I64),
                    ("class", Str),
                    ("spatial", Bool),
                    ("confidence", F64),
                    ("scores", ListF64),
                    ("features", Str),
                ],
            ),
            TableDecl::new("features", &feature_cols),
            TableDecl::new(
                "fractions",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("class", Str),
                    ("episodes", U64),
                    ("fraction", F64),
                ],
            ),
            TableDecl::new(
                "examples",
                &[
                    ("class", Str),
                    ("update", U64),
                    ("episode", I64),
                    ("confidence", F64),
                    ("t", I64),
                    ("x", F64),
                    ("y", F64),
                    ("heading", F64),
                    ("success", Bool),
                ],
            ),
        ]
    }

    fn run(
        &self,
        params: &ClassifyParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let method: Method = params
            .method
            .parse()
            .map_err(|e: String| StageError::new(format!("param `method`: {e}")))?;
        let (models, rollouts): (Vec<_>, Vec<_>) =
            ctx.inputs.iter().partition(|i| i.kind == "strategy-model");
        let [model_input] = models.as_slice() else {
            return Err(StageError::new(format!(
                "a classify instance needs exactly one strategy-model input, got {}; add `strategy_model: {{kind: strategy-model}}` to the pipeline and list it in `inputs`",
                models.len()
            )));
        };
        let model = load_model(
            method,
            &model_input.table("rules")?,
            &model_input.table("forest")?,
        )
        .map_err(|e| StageError::new(format!("{}: {e}", model_input.id)))?;
        let mut out = Columns::default();
        let mut provenance: Vec<(String, String)> = Vec::new();
        for input in rollouts {
            let traj = input.table("trajectories")?;
            if provenance.is_empty() {
                provenance = traj.metadata.clone();
            }
            let bad = |e: crate::table::TableError| {
                StageError::caused_by(format!("{}: trajectories", input.id), e)
            };
            let updates = traj.u64s("update").map_err(bad)?;
            let env_steps = traj.u64s("env_steps").map_err(bad)?;
            let mut by_update: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
            for (r, &u) in updates.iter().enumerate() {
                by_update.entry(u).or_default().push(r);
            }
            let total = by_update.len() as u64;
            for (i, (u, rows)) in by_update.into_iter().enumerate() {
                ctx.progress
                    .advance(i as u64, total, &format!("{} update {u}", input.id));
                let origin = format!("{} (update {u})", input.id);
                let episodes = read_episodes(&traj, Some(&rows), Schema::Agent, &origin)
                    .map_err(|e| StageError::caused_by(format!("{}: trajectories", input.id), e))?;
                let steps = env_steps[rows[0]];
                let labelled = model.classify(&episodes);
                out.add(u, steps, &episodes, &labelled);
            }
        }
        // The runs' train params (`param.*`) and seed, so reports can group by condition.
        let tables = out
            .tables(method)
            .into_iter()
            .map(|mut t| {
                t.metadata.extend(provenance.iter().cloned());
                t
            })
            .collect();
        Ok(StageOutput {
            tables,
            files: vec![],
            ..Default::default()
        })
    }
}

#[derive(Default)]
struct Columns {
    update: Vec<u64>,
    env_steps: Vec<u64>,
    episode: Vec<i64>,
    class: Vec<Strategy>,
    confidence: Vec<f64>,
    scores: Vec<Vec<f64>>,
    because: Vec<String>,
    features: Vec<[f64; N_FEATURES]>,
    /// Per class: (confidence, update, episode poses) of its most confident episode so far.
    best: BTreeMap<Strategy, (f64, u64, crate::analysis::trajectory::Episode)>,
}

impl Columns {
    fn add(
        &mut self,
        update: u64,
        env_steps: u64,
        episodes: &[crate::analysis::trajectory::Episode],
        labelled: &[(
            crate::analysis::strategy::Features,
            crate::analysis::strategy::Label,
        )],
    ) {
        for (ep, (f, l)) in episodes.iter().zip(labelled) {
            self.update.push(update);
            self.env_steps.push(env_steps);
            self.episode.push(ep.episode);
            self.class.push(l.strategy);
            self.confidence.push(l.confidence);
            self.scores.push(l.scores.to_vec());
            self.because.push(l.because.clone());
            self.features.push(f.values());
            let better = self
                .best
                .get(&l.strategy)
                .is_none_or(|(c, _, _)| l.confidence > *c);
            if better {
                self.best
                    .insert(l.strategy, (l.confidence, update, ep.clone()));
            }
        }
    }

    fn tables(self, method: Method) -> Vec<Table> {
        let labels = Table::new("labels")
            .with("update", Column::U64(self.update.clone()))
            .with("env_steps", Column::U64(self.env_steps.clone()))
            .with("episode", Column::I64(self.episode.clone()))
            .with(
                "class",
                Column::Str(self.class.iter().map(|s| s.label().to_string()).collect()),
            )
            .with(
                "spatial",
                Column::Bool(self.class.iter().map(|s| s.is_spatial()).collect()),
            )
            .with("confidence", Column::F64(self.confidence))
            .with("scores", Column::ListF64(self.scores))
            .with("features", Column::Str(self.because))
            .with_meta("method", method.name());
        let mut features = Table::new("features")
            .with("update", Column::U64(self.update.clone()))
            .with("episode", Column::I64(self.episode));
        for (k, name) in FEATURE_NAMES.iter().enumerate() {
            features = features.with(
                name,
                Column::F64(self.features.iter().map(|v| v[k]).collect()),
            );
        }
        // Fractions per checkpoint, every class listed (zero included) in stack order.
        let mut per: BTreeMap<u64, (u64, [u64; 5])> = BTreeMap::new();
        for ((&u, &s), &c) in self.update.iter().zip(&self.env_steps).zip(&self.class) {
            let e = per.entry(u).or_insert((s, [0; 5]));
            e.1[c.index()] += 1;
        }
        let mut fr = (vec![], vec![], vec![], vec![], vec![]);
        for (u, (s, counts)) in per {
            let n: u64 = counts.iter().sum();
            for (k, strategy) in Strategy::ALL.iter().enumerate() {
                fr.0.push(u);
                fr.1.push(s);
                fr.2.push(strategy.label().to_string());
                fr.3.push(counts[k]);
                fr.4.push(counts[k] as f64 / n as f64);
            }
        }
        let fractions = Table::new("fractions")
            .with("update", Column::U64(fr.0))
            .with("env_steps", Column::U64(fr.1))
            .with("class", Column::Str(fr.2))
            .with("episodes", Column::U64(fr.3))
            .with("fraction", Column::F64(fr.4));
        let mut ex = Examples::default();
        for (strategy, (conf, update, ep)) in &self.best {
            for k in 0..ep.x.len() {
                ex.class.push(strategy.label().to_string());
                ex.update.push(*update);
                ex.episode.push(ep.episode);
                ex.confidence.push(*conf);
                ex.t.push(k as i64);
                ex.x.push(ep.x[k]);
                ex.y.push(ep.y[k]);
                ex.heading.push(ep.heading[k]);
                ex.success.push(ep.success);
            }
        }
        vec![labels, features, fractions, ex.table()]
    }
}

#[derive(Default)]
struct Examples {
    class: Vec<String>,
    update: Vec<u64>,
    episode: Vec<i64>,
    confidence: Vec<f64>,
    t: Vec<i64>,
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    success: Vec<bool>,
}

impl Examples {
    fn table(self) -> Table {
        Table::new("examples")
            .with("class", Column::Str(self.class))
            .with("update", Column::U64(self.update))
            .with("episode", Column::I64(self.episode))
            .with("confidence", Column::F64(self.confidence))
            .with("t", Column::I64(self.t))
            .with("x", Column::F64(self.x))
            .with("y", Column::F64(self.y))
            .with("heading", Column::F64(self.heading))
            .with("success", Column::Bool(self.success))
    }
}
