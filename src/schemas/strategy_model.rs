//! What the strategy-model kind writes (docs/strategies.md): the classifiers' held-out scores and
//! the two deployed models, which classify applies.

use super::kind;

crate::table_schema! {
    /// Per method and split (held_out, training): the classifier's accuracy on the labelled set.
    pub struct Evaluation = "evaluation" in kind::STRATEGY_MODEL {
        method: String,
        split: String,
        episodes: u64,
        accuracy: f64,
        spatial_accuracy: f64,
        /// The confusion-matrix cells in row order (truth-major).
        confusion: Vec<u64>,
    }
}

crate::table_schema! {
    /// The tuned thresholds of the rules model, one row each.
    pub struct RulesTable = "rules" in kind::STRATEGY_MODEL {
        threshold: String,
        value: f64,
    }
}

crate::table_schema! {
    /// The forest model, one row per node, by tree then node: a split's feature, threshold and
    /// children; a leaf's class distribution (feature, left and right −1, threshold NaN). The
    /// forest's shape and parameters are the table's metadata. `Forest::to_table` writes and
    /// `Forest::from_table` reads this layout (src/analysis/forest.rs), also under other names
    /// (the tools' model files).
    pub struct ForestNodes = "forest" in kind::STRATEGY_MODEL {
        tree: u32,
        node: u32,
        feature: i64,
        threshold: f64,
        left: i64,
        right: i64,
        proba: Vec<f64>,
    }
}
