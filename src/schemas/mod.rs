//! The contracts between stage kinds: the schemas of tables that one kind writes and another reads.
//! A schema lives here, below both the writer and the reader, so neither imports the other and a
//! renamed column fails to compile in every reader instead of turning into a silent "no data".
//!
//! A contract ([`Contract`](crate::table::Contract)) is declared with
//! [`table_schema!`](crate::table_schema)'s `in kind::X`, which ties the table to the kind that
//! writes it; [`InputInstance::read`](crate::pipeline::stage::InputInstance::read) (or
//! [`read_table`](crate::pipeline::stage::InputInstance::read_table), the stored table for a
//! reader that parses it through the contract itself) and the figures' `Sources::tables` take
//! nothing but the type, so a reader cannot ask the wrong kind for a table either.
//!
//! ```compile_fail
//! // A column read by a name the contract does not have fails to compile (the train kind's
//! // `episodes` table has `length`, not `len`):
//! fn lengths(e: &mwm_pipe::schemas::train::Episodes) -> &Vec<u32> {
//!     &e.len
//! }
//! ```
//!
//! ```
//! // The same read by the contract's name compiles.
//! fn lengths(e: &mwm_pipe::schemas::train::Episodes) -> &Vec<u32> {
//!     &e.length
//! }
//! ```

pub mod checkpoint;
pub mod classify;
pub mod compare_to_biology;
pub mod gradient_cosine;
pub mod report;
pub mod representation_score;
pub mod rollout_collect;
pub mod strategy_model;
pub mod train;

/// Every stage kind's name, once: each kind's `Kind::KIND` is one of these, and so is the kind of
/// every contract, so the writer and its readers cannot spell a kind two ways.
pub mod kind {
    pub const TRAIN: &str = "train";
    pub const CHECKPOINT: &str = "checkpoint";
    pub const ROLLOUT_COLLECT: &str = "rollout-collect";
    pub const STRATEGY_MODEL: &str = "strategy-model";
    pub const CLASSIFY: &str = "classify";
    pub const REPRESENTATION_SCORE: &str = "representation-score";
    pub const GRADIENT_COSINE: &str = "gradient-cosine";
    pub const COMPARE_TO_BIOLOGY: &str = "compare-to-biology";
    pub const REPORT: &str = "report";
    pub const FINDINGS: &str = "findings";
}
