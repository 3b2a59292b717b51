//! What the representation-score kind writes (§I): the first actor layer's maps, each unit's
//! scores and each agent's summary (the representation figures read them).

use super::kind;

crate::table_schema! {
    /// Per checkpoint and unit, its spatial and direction maps (cells as in `tool score`'s `maps`).
    pub struct Maps = "maps" in kind::REPRESENTATION_SCORE {
        update: u64,
        env_steps: u64,
        unit: i64,
        /// spatial or direction.
        kind: String,
        cell: i64,
        value: f64,
    }
}

crate::table_schema! {
    /// Per checkpoint and unit, its four scores.
    pub struct Scores = "scores" in kind::REPRESENTATION_SCORE {
        update: u64,
        env_steps: u64,
        unit: i64,
        spatial_score: f64,
        direction_score: f64,
        spatial_info: f64,
        mvl: f64,
    }
}

crate::table_schema! {
    /// Per checkpoint, the scores' means over units, and the share of episodes a classify input
    /// labelled `direct` (none without one).
    pub struct AgentScores = "agent" in kind::REPRESENTATION_SCORE {
        update: u64,
        env_steps: u64,
        spatial_score: f64,
        direction_score: f64,
        spatial_info: f64,
        mvl: f64,
        direct_fraction: Option<f64>,
    }
}
