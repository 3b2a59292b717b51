//! What the checkpoint kind writes (§E.1): the train run's checkpoints and observation normalisers
//! at the selected updates. Its readers (rollout-collect, representation-score, gradient-cosine)
//! take a train or a checkpoint instance alike, so they read these tables as the train kind's
//! [`Checkpoints`](super::train::Checkpoints) and [`ObsRms`](super::train::ObsRms), whose columns
//! these tables repeat after their own `requested_step`.

use super::kind;

crate::table_schema! {
    /// The selected rows of the train instance's `checkpoints`, each with the env step it was
    /// selected for.
    pub struct Selected = "checkpoints" in kind::CHECKPOINT {
        requested_step: u64,
        update: u64,
        env_steps: u64,
        param: String,
        shape: Vec<u64>,
        values: Vec<f32>,
    }
}

crate::table_schema! {
    /// The selected rows of the train instance's `obs_rms`, each with the env step it was selected
    /// for.
    pub struct SelectedObsRms = "obs_rms" in kind::CHECKPOINT {
        requested_step: u64,
        update: u64,
        env_steps: u64,
        mean: Vec<f64>,
        var: Vec<f64>,
        count: f64,
    }
}
