//! Stage kinds. Each kind is one file implementing [`Stage`] plus one line in [`REGISTRY`].
//!
//! A stage declares its parameters (with the paper's defaults) by resolving the YAML params into a
//! canonical, fully defaulted map — unknown or ill-typed params are errors naming the param. Its
//! `run` reads input instances' tables from the store and returns its own tables.

pub mod checkpoint;
pub mod report;
pub mod train;

use crate::pipeline::stage::Registry;
pub use crate::pipeline::stage::{
    Canonical, InputInstance, ParamError, ParamValue, Stage, StageContext, StageError, StageOutput,
};

/// Every stage kind. Adding a kind: a file in `src/stages/` and a line here.
pub const REGISTRY: Registry =
    Registry::new(&[&train::Train, &checkpoint::Checkpoint, &report::Report]);

/// Rejects params not in `known` (shared by kinds with a fixed param list).
pub fn reject_unknown(
    params: &[(String, ParamValue)],
    known: &[&str],
    kind: &str,
) -> Result<(), ParamError> {
    for (k, _) in params {
        if !known.contains(&k.as_str()) {
            return Err(ParamError {
                param: k.clone(),
                message: format!("unknown parameter of stage kind `{kind}`"),
                hint: Some(format!("known parameters: {}", known.join(", "))),
            });
        }
    }
    Ok(())
}
