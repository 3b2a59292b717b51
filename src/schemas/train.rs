//! What the train kind writes (§D.4): the learning curve, the training episodes, the checkpoints'
//! weights and their observation normalisers (the checkpoint kind and the learning figures read
//! them).

use super::kind;

crate::table_schema! {
    /// The `curve` table: one row per update (§D.4 logging).
    pub struct Curve = "curve" in kind::TRAIN {
        update: u64,
        env_steps: u64,
        episodes: u64,
        mean_episode_length: f64,
        success_rate: f64,
        policy_loss: f64,
        value_loss: f64,
        entropy: f64,
        aux_loss: f64,
        approx_kl: f64,
        clip_fraction: f64,
        grad_norm: f64,
    }
}

crate::table_schema! {
    /// The `episodes` table: one row per finished training episode.
    pub struct Episodes = "episodes" in kind::TRAIN {
        /// The global env step the episode ended at.
        env_step: u64,
        length: u32,
        ret as "return": f64,
        success: bool,
    }
}

crate::table_schema! {
    /// The `checkpoints` table: one row per (checkpoint, parameter tensor), weights in the shared
    /// flat layout's order.
    pub struct Checkpoints = "checkpoints" in kind::TRAIN, kind::CHECKPOINT {
        update: u64,
        env_steps: u64,
        param: String,
        shape: Vec<u64>,
        values: Vec<f32>,
    }
}

crate::table_schema! {
    /// The `obs_rms` table: one row per checkpoint, the observation normaliser's running statistics.
    pub struct ObsRms = "obs_rms" in kind::TRAIN, kind::CHECKPOINT {
        update: u64,
        env_steps: u64,
        mean: Vec<f64>,
        var: Vec<f64>,
        count: f64,
    }
}
