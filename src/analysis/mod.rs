//! Pure analysis functions over in-memory tables and arrays (no file I/O, no simulation):
//! learning-curve smoothing, trajectory checks and features, strategy classification (rules and
//! forest) and its scoring against hand labels, animal-track classes, gradient-cosine statistics,
//! representation scores and their summaries across agents, the comparison with biology and the
//! findings. What runs the agent to produce their inputs (evaluation rollouts, the gradient probe)
//! is in [`crate::agent`]; reading label files is in [`crate::readers`].

pub mod activations;
pub mod agent_scores;
pub mod animal;
pub mod animal_model;
pub mod aux_losses;
pub mod biology;
pub mod classify;
pub mod curves;
pub mod findings;
pub mod forest;
pub mod gradients;
pub mod images;
pub mod labels;
pub mod model;
pub mod performance;
pub mod representation;
pub mod stats;
pub mod strategy;
pub mod trajectory;
pub mod verdict;
