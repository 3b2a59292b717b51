//! Stage kinds. Each kind is one file implementing [`Stage`] plus one line in `kinds!` (which
//! declares its module and its place in [`REGISTRY`]).
//!
//! A kind implements [`Kind`]: a params struct (serde, defaults = the paper's, a doc comment per
//! field), the tables it returns, and a `run` that gets the typed params and reads its inputs' tables.
//! How to add one: docs/stages.md.

pub mod common;

use crate::pipeline::stage::Registry;
pub use crate::pipeline::stage::{
    Calibration, InputInstance, Kind, ParamError, Stage, StageContext, StageError, StageOutput,
    TableDecl,
};

/// Declares the kind modules and [`REGISTRY`] from one list of `module::Kind`, in registry order.
macro_rules! kinds {
    ($($module:ident :: $kind:ident),* $(,)?) => {
        $(pub mod $module;)*

        /// Every stage kind. Adding a kind: a file in `src/stages/` and a line in `kinds!`.
        pub const REGISTRY: Registry = Registry::new(&[$(&$module::$kind),*]);
    };
}

kinds!(
    train::Train,
    checkpoint::Checkpoint,
    rollout_collect::RolloutCollect,
    strategy_model::StrategyModel,
    classify::Classify,
    representation_score::RepresentationScore,
    gradient_cosine::GradientCosine,
    compare_to_biology::CompareToBiology,
    report::Report,
    findings::Findings,
);
