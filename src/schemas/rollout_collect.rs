//! What the rollout-collect kind writes (§E.1, §F.2): every pose of every evaluation episode and
//! one row per episode; classify reads the poses as episodes (src/analysis/trajectory.rs).

use super::kind;

crate::table_schema! {
    /// One row per pose of every evaluation episode.
    pub struct Trajectories = "trajectories" in kind::ROLLOUT_COLLECT {
        update: u64,
        env_steps: u64,
        episode: i64,
        /// 0 at the start pose, `t` after `t` actions.
        t: i64,
        x: f64,
        y: f64,
        heading: f64,
        /// The action into this pose (none at the start).
        action: Option<i64>,
        /// The reward of that action (none at the start).
        reward: Option<f64>,
        /// The first actor layer's activations at this pose.
        actor0: Vec<f32>,
    }
}

crate::table_schema! {
    /// One row per evaluation episode: its start pose, length and outcome.
    pub struct Episodes = "episodes" in kind::ROLLOUT_COLLECT {
        update: u64,
        env_steps: u64,
        episode: i64,
        start_x: f64,
        start_y: f64,
        start_heading: f64,
        length: i64,
        success: bool,
    }
}
