//! Pure analysis functions (no I/O): learning-curve smoothing, evaluation rollouts of a policy;
//! behaviour classification, gradient cosines and representation scores follow in their own modules.

pub mod activations;
pub mod animal;
pub mod biology;
pub mod classify;
pub mod curves;
pub mod findings;
pub mod forest;
pub mod gradients;
pub mod images;
pub mod labels;
pub mod model;
pub mod representation;
pub mod rollouts;
pub mod stats;
pub mod strategy;
pub mod trajectory;
