//! The stage contract: what the engine knows of a stage kind, and what a running instance gets.
//!
//! The engine names no kind. The kinds live outside `src/pipeline/` and reach the loader and the
//! executor through a [`Registry`] (the binary passes the real one; engine tests pass small fakes).

use crate::pipeline::yaml::Scalar;
use crate::progress::Progress;
use crate::table::Table;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Fully resolved parameters: every param of the kind, defaults filled in, values normalised to text.
pub type Canonical = BTreeMap<String, String>;

/// A parameter problem found while resolving.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The offending parameter (empty when the problem is not tied to one).
    pub param: String,
    pub message: String,
    pub hint: Option<String>,
}

/// One param as written in the pipeline (after `${axis}` interpolation).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Scalar(Scalar),
    List(Vec<Scalar>),
}

impl ParamValue {
    /// Text form for parsers that take text (lists joined by `,`).
    pub fn text(&self) -> String {
        match self {
            ParamValue::Scalar(s) => s.text(),
            ParamValue::List(items) => items.iter().map(Scalar::text).collect::<Vec<_>>().join(","),
        }
    }
}

/// An upstream instance as a stage sees it.
#[derive(Debug, Clone)]
pub struct InputInstance {
    /// Name of the upstream stage in the pipeline.
    pub stage: String,
    /// Kind of the upstream stage.
    pub kind: &'static str,
    /// Its instance id, e.g. `fit[seed=0,aux=none]`.
    pub id: String,
    /// Matrix values of the instance, in matrix order.
    pub cell: Vec<(String, String)>,
    pub params: Canonical,
    /// Its folder in the store.
    pub dir: PathBuf,
}

impl InputInstance {
    /// Reads one of the instance's tables (hash-verified by the store before the stage runs).
    pub fn table(&self, name: &str) -> Result<Table, StageError> {
        Table::read_parquet(&self.dir.join(format!("{name}.parquet")))
            .map_err(|e| StageError(e.to_string()))
    }
}

/// What a running stage instance gets.
pub struct StageContext<'a> {
    pub pipeline: &'a str,
    pub instance: &'a str,
    pub params: &'a Canonical,
    pub inputs: &'a [InputInstance],
    /// A folder that survives a killed run (for resumable progress); removed when the instance is done.
    pub work_dir: PathBuf,
    /// How often to save resumable state into `work_dir` (`run --snapshot-every`).
    pub snapshot_every: std::time::Duration,
    pub threads: usize,
    pub progress: &'a mut dyn Progress,
}

/// What a stage instance produces.
#[derive(Debug, Default)]
pub struct StageOutput {
    pub tables: Vec<Table>,
    /// Other files (figures, HTML), stored beside the tables.
    pub files: Vec<(String, Vec<u8>)>,
}

/// A stage failure (its message goes to the instance's log and the run summary).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct StageError(pub String);

/// A stage kind.
pub trait Stage: Sync {
    /// Name used as `kind:` in pipeline files.
    fn kind(&self) -> &'static str;
    /// Bumped when the kind's outputs change meaning; part of every cache key.
    fn version(&self) -> u32;
    /// One line for `mwm-pipe` help and errors.
    fn about(&self) -> &'static str;
    /// The kinds this stage accepts as inputs (empty = any).
    fn input_kinds(&self) -> &'static [&'static str];
    /// Checks and normalises the params; every param of the kind appears in the result.
    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError>;
    /// Computes the instance.
    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError>;
    /// Whether the instance's files are published to `reports/<pipeline>/<stage>/`.
    fn publishes(&self) -> bool {
        false
    }
    /// The random seed among the resolved params, recorded in every entry's metadata.
    fn seed(&self, _params: &Canonical) -> Option<String> {
        None
    }
}

/// The stage kinds a pipeline may use.
#[derive(Clone, Copy)]
pub struct Registry {
    kinds: &'static [&'static dyn Stage],
}

impl Registry {
    pub const fn new(kinds: &'static [&'static dyn Stage]) -> Registry {
        Registry { kinds }
    }

    /// The kind named `name`.
    pub fn find(&self, name: &str) -> Option<&'static dyn Stage> {
        self.kinds.iter().copied().find(|s| s.kind() == name)
    }

    pub fn kinds(&self) -> &'static [&'static dyn Stage] {
        self.kinds
    }
}
