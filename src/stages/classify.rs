//! `classify`: the navigation strategy of every evaluation episode (§G), from `rollout-collect`
//! inputs with the model of a `strategy-model` input.
//!
//! Tables: `labels` (one row per checkpoint and episode: class, spatial, confidence, per-class
//! scores and the features that decided it), `features` (every trajectory feature), `fractions`
//! (per checkpoint, the share of episodes of each class: the paper's stacked plots), and `examples`
//! (per class, the poses of its most confident episode: the paper's Fig. 3).

use super::common::load_model;
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::model::Method;
use crate::analysis::strategy::{Strategy, FEATURE_NAMES, N_FEATURES};
use crate::analysis::trajectory::rollout_episodes;
use crate::schemas::classify::{Examples, Fractions, Labels};
use crate::schemas::kind;
use crate::schemas::rollout_collect::Trajectories;
use crate::table::Table;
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
    const KIND: &'static str = kind::CLASSIFY;
    /// 2: 40 features (the first run's, docs/strategies.md); the forest's call is balanced (its
    /// probabilities divided by each class's share of the fitting set).
    const VERSION: u32 = 2;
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

    /// An instance costs about 20,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (107 instances: 20,698 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 20_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![
            Labels::decl(),
            FeatureTable::decl(),
            Fractions::decl(),
            Examples::decl(),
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
            ctx.inputs.iter().partition(|i| i.kind == kind::STRATEGY_MODEL);
        let [model_input] = models.as_slice() else {
            return Err(StageError::new(format!(
                "a classify instance needs exactly one strategy-model input, got {}; add `strategy_model: {{kind: strategy-model}}` to the pipeline and list it in `inputs`",
                models.len()
            )));
        };
        let model = load_model(method, model_input)?;
        let mut out = Columns::default();
        let mut provenance: Vec<(String, String)> = Vec::new();
        for input in rollouts {
            let traj = input.read::<Trajectories>()?;
            if provenance.is_empty() {
                provenance = traj.metadata.clone();
            }
            let mut by_update: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
            for (r, &u) in traj.rows.update.iter().enumerate() {
                by_update.entry(u).or_default().push(r);
            }
            let total = by_update.len() as u64;
            for (i, (u, rows)) in by_update.into_iter().enumerate() {
                ctx.progress
                    .advance(i as u64, total, &format!("{} update {u}", input.id));
                let origin = format!("{} (update {u})", input.id);
                let episodes = rollout_episodes(&traj.rows, &rows, &origin)
                    .map_err(|e| StageError::caused_by(format!("{}: trajectories", input.id), e))?;
                let steps = traj.rows.env_steps[rows[0]];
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
        let labels = Labels {
            update: self.update.clone(),
            env_steps: self.env_steps.clone(),
            episode: self.episode.clone(),
            class: self.class.iter().map(|s| s.label().to_string()).collect(),
            spatial: self.class.iter().map(|s| s.is_spatial()).collect(),
            confidence: self.confidence,
            scores: self.scores,
            features: self.because,
        }
        .into_table()
        .with_meta("method", method.name());
        let features = FeatureTable {
            update: self.update.clone(),
            episode: self.episode,
            values: (0..N_FEATURES)
                .map(|k| self.features.iter().map(|v| v[k]).collect())
                .collect(),
        }
        .into_table();
        // Fractions per checkpoint, every class listed (zero included) in stack order.
        let mut per: BTreeMap<u64, (u64, [u64; 5])> = BTreeMap::new();
        for ((&u, &s), &c) in self.update.iter().zip(&self.env_steps).zip(&self.class) {
            let e = per.entry(u).or_insert((s, [0; 5]));
            e.1[c.index()] += 1;
        }
        let mut fractions = Fractions::default();
        for (u, (s, counts)) in per {
            let n: u64 = counts.iter().sum();
            for (k, strategy) in Strategy::ALL.iter().enumerate() {
                fractions.update.push(u);
                fractions.env_steps.push(s);
                fractions.class.push(strategy.label().to_string());
                fractions.episodes.push(counts[k]);
                fractions.fraction.push(counts[k] as f64 / n as f64);
            }
        }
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
        vec![labels, features, fractions.into_table(), ex.into_table()]
    }
}

crate::table_schema! {
    /// Every trajectory feature of every episode.
    pub struct FeatureTable = "features" {
        update: u64,
        episode: i64;
        ..values: f64 = FEATURE_NAMES
    }
}
