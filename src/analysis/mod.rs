//! Pure analysis functions (no I/O): learning-curve smoothing, evaluation rollouts of a policy;
//! behaviour classification, gradient cosines and representation scores follow in their own modules.

pub mod curves;
pub mod rollouts;
