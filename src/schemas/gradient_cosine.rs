//! What the gradient-cosine kind writes (§H.2): per small batch, per checkpoint and for the reward
//! tasks the running mean; the report's gradient figures read them.

use super::kind;

crate::table_schema! {
    /// One row per small batch: its cosine (and, for reward tasks, the goal rewards it earned).
    pub struct Cosines = "cosines" in kind::GRADIENT_COSINE {
        update: u64,
        env_steps: u64,
        task: String,
        batch: i64,
        goal_rewards: Option<i64>,
        cosine: f64,
    }
}

crate::table_schema! {
    /// Per checkpoint, then pooled over all (update and env_steps null): mean cosine and its
    /// Student-t 95 % interval.
    pub struct Summary = "summary" in kind::GRADIENT_COSINE {
        task: String,
        update: Option<i64>,
        env_steps: Option<i64>,
        n: u64,
        mean: f64,
        ci_low: f64,
        ci_high: f64,
    }
}

crate::table_schema! {
    /// Reward tasks: the cosine against the goal rewards a batch earned, with its running mean.
    pub struct RunningMean = "running_mean" in kind::GRADIENT_COSINE {
        task: String,
        goal_rewards: i64,
        batches: u64,
        mean_cosine: f64,
        running_mean: f64,
    }
}
