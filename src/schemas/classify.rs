//! What the classify kind writes for others: each episode's strategy label, the strategy fractions
//! per checkpoint and the example episodes (the strategy figures, representation-score and
//! compare-to-biology read them).

use super::kind;

crate::table_schema! {
    /// One row per checkpoint and episode: its class and what decided it.
    pub struct Labels = "labels" in kind::CLASSIFY {
        update: u64,
        env_steps: u64,
        episode: i64,
        class: String,
        spatial: bool,
        confidence: f64,
        /// Per class, in stack order.
        scores: Vec<f64>,
        /// The features that decided the class.
        features: String,
    }
}

crate::table_schema! {
    /// Per checkpoint, the share of episodes of each class (every class, zero included, in stack
    /// order): the paper's stacked plots.
    pub struct Fractions = "fractions" in kind::CLASSIFY {
        update: u64,
        env_steps: u64,
        class: String,
        episodes: u64,
        fraction: f64,
    }
}

crate::table_schema! {
    /// Per class, the poses of its most confident episode (the paper's Fig. 3).
    pub struct Examples = "examples" in kind::CLASSIFY {
        class: String,
        update: u64,
        episode: i64,
        confidence: f64,
        t: i64,
        x: f64,
        y: f64,
        heading: f64,
        success: bool,
    }
}
