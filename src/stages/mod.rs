//! Stage kinds. Each kind is one file implementing [`Stage`] plus one line in [`REGISTRY`].
//!
//! A kind implements [`Kind`]: a params struct (serde, defaults = the paper's, a doc comment per
//! field), the tables it returns, and a `run` that gets the typed params and reads its inputs' tables.
//! How to add one: docs/stages.md.

pub mod checkpoint;
pub mod classify;
pub mod common;
pub mod compare_to_biology;
pub mod findings;
pub mod gradient_cosine;
pub mod report;
pub mod representation_score;
pub mod rollout_collect;
pub mod strategy_model;
pub mod train;

use crate::pipeline::stage::Registry;
pub use crate::pipeline::stage::{
    InputInstance, Kind, ParamError, Stage, StageContext, StageError, StageOutput, TableDecl,
};

/// Every stage kind. Adding a kind: a file in `src/stages/` and a line here.
pub const REGISTRY: Registry = Registry::new(&[
    &train::Train,
    &checkpoint::Checkpoint,
    &rollout_collect::RolloutCollect,
    &strategy_model::StrategyModel,
    &classify::Classify,
    &representation_score::RepresentationScore,
    &gradient_cosine::GradientCosine,
    &compare_to_biology::CompareToBiology,
    &report::Report,
    &findings::Findings,
]);
