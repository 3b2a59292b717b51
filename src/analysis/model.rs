//! Strategy classifiers fitted on the labelled set: §G.4's rules with tuned thresholds, and a random
//! forest on the same features; how each scores on the held-out third; applying either to episodes.

use super::classify::{Confusion, LabelledSet};
use super::forest::{Forest, ForestError, ForestParams};
use super::strategy::{features, Features, Label, Rules, Strategy, FEATURE_NAMES};
use super::trajectory::Episode;

/// A fitted classifier.
pub enum Model {
    Rules(Rules),
    Forest(Forest),
}

/// The classification methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Rules,
    Forest,
}

impl Method {
    pub const ALL: [Method; 2] = [Method::Rules, Method::Forest];

    pub fn name(self) -> &'static str {
        match self {
            Method::Rules => "rules",
            Method::Forest => "forest",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method `{s}`: expected forest or rules"))
    }
}

fn rows(fs: &[Features]) -> Vec<Vec<f64>> {
    fs.iter().map(|f| f.values().to_vec()).collect()
}

impl Model {
    /// Fits `method` on the episodes `fs` labelled `labels`.
    pub fn fit(
        method: Method,
        fs: &[Features],
        labels: &[Strategy],
        forest: &ForestParams,
    ) -> Result<Model, ForestError> {
        Ok(match method {
            Method::Rules => Model::Rules(Rules::default().tune(fs, labels)),
            Method::Forest => {
                let y: Vec<usize> = labels.iter().map(|s| s.index()).collect();
                Model::Forest(Forest::fit(&rows(fs), &y, Strategy::ALL.len(), forest)?)
            }
        })
    }

    /// The label of one episode's features: for the forest, class probabilities are the scores and
    /// the most important features (by mean impurity decrease) with their values say why.
    pub fn label(&self, f: &Features) -> Label {
        match self {
            Model::Rules(r) => r.classify(f),
            Model::Forest(forest) => forest_label(
                &importance_order(forest),
                forest.class_shares(),
                f,
                &forest.predict_proba(&f.values()),
            ),
        }
    }

    /// Labels every episode (the forest predicts all of them in one batch, which is several times
    /// faster than one by one).
    pub fn classify(&self, episodes: &[Episode]) -> Vec<(Features, Label)> {
        let fs: Vec<Features> = episodes.iter().map(features).collect();
        match self {
            Model::Rules(r) => fs.into_iter().map(|f| (f, r.classify(&f))).collect(),
            Model::Forest(forest) => {
                let p = forest.predict_proba_many(&rows(&fs));
                let order = importance_order(forest);
                fs.into_iter()
                    .zip(p)
                    .map(|(f, p)| (f, forest_label(&order, forest.class_shares(), &f, &p)))
                    .collect()
            }
        }
    }
}

/// The four most important features of a forest (by mean impurity decrease), most important first.
fn importance_order(forest: &Forest) -> Vec<usize> {
    let imp = forest.importances();
    let mut order: Vec<usize> = (0..imp.len()).collect();
    order.sort_by(|&a, &b| imp[b].total_cmp(&imp[a]));
    order.truncate(4);
    order
}

/// A forest's label from its class probabilities `p`; `order` names the features that say why.
///
/// Each probability is divided by its class's share of the fitting set (`shares`) before the
/// largest is taken: the forest's probabilities lean toward the common classes (the corner test is
/// 8 % of the labels), and dividing by the prior is the call that would be right most often if
/// every class were equally common, so a rare class is found about as often as a common one
/// (docs/strategies.md: corner-test recall on unseen agents 75 % → 94 %).
fn forest_label(order: &[usize], shares: &[f64], f: &Features, p: &[f64]) -> Label {
    // §G.1's definitions: the spatial classes reach the platform and stuck does not, so a class the
    // episode's outcome rules out gets no score.
    let ok = f.success > 0.5;
    let possible = |s: Strategy| s == Strategy::Circling || (s == Strategy::Stuck) != ok;
    let mut scores = [0.0; 5];
    for (((sc, v), s), &share) in scores.iter_mut().zip(p).zip(Strategy::ALL).zip(shares) {
        *sc = if possible(s) && share > 0.0 {
            *v / share
        } else {
            0.0
        };
    }
    let total: f64 = scores.iter().sum();
    if total > 0.0 {
        scores.iter_mut().for_each(|v| *v /= total);
    } else {
        let fallback = if ok {
            Strategy::Indirect
        } else {
            Strategy::Stuck
        };
        scores[fallback.index()] = 1.0;
    }
    let best = (0..5).fold(0, |b, k| if scores[k] > scores[b] { k } else { b });
    let values = f.values();
    let because = order
        .iter()
        .map(|&k| format!("{}={:.2}", FEATURE_NAMES[k], values[k]))
        .collect::<Vec<_>>()
        .join(", ");
    Label {
        strategy: Strategy::ALL[best],
        scores,
        confidence: scores[best],
        because,
    }
}

/// How a method scores when fitted on the labelled set's training part and tested on its held-out
/// third (and, for reference, on the part it was fitted on).
pub struct Evaluation {
    pub method: Method,
    pub held_out: Confusion,
    /// The held-out episodes whose label is not marked ambiguous.
    pub held_out_clear: Confusion,
    pub training: Confusion,
    /// Held-out episodes it got wrong: (index into the set, predicted).
    pub errors: Vec<(usize, Strategy)>,
}

/// Fits each method on the training part of `set` and scores it on both parts.
pub fn evaluate(set: &LabelledSet, forest: &ForestParams) -> Result<Vec<Evaluation>, ForestError> {
    let fs: Vec<Features> = set.episodes.iter().map(features).collect();
    let (mut train_f, mut train_l) = (Vec::new(), Vec::new());
    for ((f, l), h) in fs.iter().zip(&set.labels).zip(&set.held_out) {
        if !h {
            train_f.push(*f);
            train_l.push(*l);
        }
    }
    let mut out = Vec::new();
    for method in Method::ALL {
        let model = Model::fit(method, &train_f, &train_l, forest)?;
        let (mut held_out, mut clear, mut training) = (
            Confusion::default(),
            Confusion::default(),
            Confusion::default(),
        );
        let mut errors = Vec::new();
        for (k, f) in fs.iter().enumerate() {
            let (l, p) = (set.labels[k], model.label(f).strategy);
            if set.held_out[k] {
                held_out.add(l, p);
                if !set.ambiguous[k] {
                    clear.add(l, p);
                }
                if l != p {
                    errors.push((k, p));
                }
            } else {
                training.add(l, p);
            }
        }
        out.push(Evaluation {
            method,
            held_out,
            held_out_clear: clear,
            training,
            errors,
        });
    }
    Ok(out)
}

/// How a cross-validation groups the labelled episodes: every fold holds out whole groups, so a
/// model is scored on agents (or conditions) it never saw while fitting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grouping {
    /// One group per agent: the whole source name (`variant/aux/seed=N`).
    Agent,
    /// One group per condition: the source without its seed (`variant/aux`).
    Condition,
}

impl Grouping {
    pub fn name(self) -> &'static str {
        match self {
            Grouping::Agent => "agent",
            Grouping::Condition => "condition",
        }
    }

    /// The group of an episode from its source name. A source without a trailing `seed=…`
    /// component (a file name) is its own condition.
    pub fn key(self, source: &str) -> String {
        match self {
            Grouping::Agent => source.to_string(),
            Grouping::Condition => match source.rsplit_once('/') {
                Some((condition, seed)) if seed.starts_with("seed=") => condition.to_string(),
                _ => source.to_string(),
            },
        }
    }
}

/// Leave-one-group-out folds: for each distinct group (in sorted order), the indices of the
/// episodes it holds out. Every episode is held out by exactly one fold, and a fold's fitting part
/// (every other index) holds no episode of its group.
pub fn group_folds(groups: &[String]) -> Vec<(String, Vec<usize>)> {
    let mut by: std::collections::BTreeMap<&str, Vec<usize>> = std::collections::BTreeMap::new();
    for (k, g) in groups.iter().enumerate() {
        by.entry(g.as_str()).or_default().push(k);
    }
    by.into_iter().map(|(g, v)| (g.to_string(), v)).collect()
}

/// One fold of a cross-validation: the group it held out and the predictions on its episodes.
pub struct Fold {
    pub group: String,
    /// (index into the labelled set, predicted class) for every held-out episode.
    pub predictions: Vec<(usize, Strategy)>,
}

impl Fold {
    /// The fold's confusion matrix over the held-out episodes `keep` accepts.
    pub fn confusion(&self, labels: &[Strategy], keep: impl Fn(usize) -> bool) -> Confusion {
        let mut c = Confusion::default();
        for &(k, p) in self.predictions.iter().filter(|(k, _)| keep(*k)) {
            c.add(labels[k], p);
        }
        c
    }
}

/// A method's grouped cross-validation: one fold per held-out group.
pub struct CrossValidation {
    pub method: Method,
    pub folds: Vec<Fold>,
}

impl CrossValidation {
    /// Every fold's held-out predictions in one matrix (each labelled episode counted once).
    pub fn pooled(&self, labels: &[Strategy], keep: impl Fn(usize) -> bool) -> Confusion {
        let mut c = Confusion::default();
        for f in &self.folds {
            c.merge(&f.confusion(labels, &keep));
        }
        c
    }
}

/// Held-out episodes' indices and predicted strategies of one fold, or why it could not be fitted.
type FoldPredictions = Result<Vec<(usize, Strategy)>, ForestError>;

/// Fits each method once per fold of `groups` (one group name per labelled episode) on the episodes
/// of the other groups and predicts the fold's own. Folds run on up to `threads` threads; the
/// result does not depend on how many.
pub fn cross_validate(
    set: &LabelledSet,
    groups: &[String],
    forest: &ForestParams,
    threads: usize,
) -> Result<Vec<CrossValidation>, ForestError> {
    let fs: Vec<Features> = set.episodes.iter().map(features).collect();
    let folds = group_folds(groups);
    let fit_fold =
        |method: Method, held: &[usize]| -> Result<Vec<(usize, Strategy)>, ForestError> {
            let mut out = vec![false; fs.len()];
            for &k in held {
                out[k] = true;
            }
            let (train_f, train_l): (Vec<Features>, Vec<Strategy>) = (0..fs.len())
                .filter(|&k| !out[k])
                .map(|k| (fs[k], set.labels[k]))
                .unzip();
            let model = Model::fit(method, &train_f, &train_l, forest)?;
            Ok(held
                .iter()
                .map(|&k| (k, model.label(&fs[k]).strategy))
                .collect())
        };
    let jobs: Vec<(Method, usize)> = Method::ALL
        .into_iter()
        .flat_map(|m| (0..folds.len()).map(move |f| (m, f)))
        .collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, FoldPredictions)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.clamp(1, jobs.len().max(1)))
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let j = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&(method, f)) = jobs.get(j) else {
                            break mine;
                        };
                        mine.push((j, fit_fold(method, &folds[f].1)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    results.sort_by_key(|(j, _)| *j);
    // Jobs are method-major, so each method takes the next `folds.len()` results in fold order.
    let mut done = results.into_iter().map(|(_, r)| r);
    Method::ALL
        .into_iter()
        .map(|method| {
            let folds = folds
                .iter()
                .zip(done.by_ref())
                .map(|((group, _), r)| {
                    Ok(Fold {
                        group: group.clone(),
                        predictions: r?,
                    })
                })
                .collect::<Result<Vec<Fold>, ForestError>>()?;
            Ok(CrossValidation { method, folds })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rare_class_wins_when_its_probability_is_large_for_its_share() {
        let success = Features {
            success: 1.0,
            ..Features::default()
        };
        // Indirect is the most probable, but corner tests are a tenth of the fitting set.
        let p = [0.05, 0.5, 0.3, 0.15, 0.0];
        let shares = [0.3, 0.3, 0.1, 0.2, 0.1];
        let l = forest_label(&[0], &shares, &success, &p);
        assert_eq!(l.strategy, Strategy::CornerTest);
        // 0.3 / 0.1 = 3 against 0.5 / 0.3 = 1.67, 0.15 / 0.2, 0.05 / 0.3: normalised over the four
        // classes a success allows.
        let total = 0.05 / 0.3 + 0.5 / 0.3 + 3.0 + 0.75;
        assert!((l.confidence - 3.0 / total).abs() < 1e-12, "{l:?}");
        assert_eq!(l.scores[4], 0.0, "a success is never stuck");
        // With equal shares the most probable class wins, as without the division.
        let even = [0.2; 5];
        assert_eq!(
            forest_label(&[0], &even, &success, &p).strategy,
            Strategy::Indirect
        );
        // A class absent from the fitting set (share 0) is never called.
        let absent = [0.3, 0.3, 0.0, 0.3, 0.1];
        assert_eq!(
            forest_label(&[0], &absent, &success, &p).strategy,
            Strategy::Indirect
        );
    }
}
