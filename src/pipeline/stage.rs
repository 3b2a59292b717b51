//! The stage contract: what the engine knows of a stage kind, and what a running instance gets.
//!
//! The engine names no kind. The kinds live outside `src/pipeline/` and reach the loader and the
//! executor through a [`Registry`] (the binary passes the real one; engine tests pass small fakes).
//! A kind is written against [`Kind`] — typed params, declared tables, a `run` that gets the typed
//! params — and the blanket impl turns it into the object-safe [`Stage`] the engine calls.

use crate::params::Documented;
pub use crate::params::{ParamDoc, ParamError, ParamValue};
use crate::progress::Progress;
pub use crate::table::TableDecl;
use crate::table::{ColumnType, Contract, Table};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Fully resolved parameters: every param of the kind, defaults filled in, each value in its
/// canonical JSON form (equal meanings ⇒ equal values ⇒ equal keys).
pub type Canonical = BTreeMap<String, Value>;

/// A canonical value as text for people (strings without quotes).
pub fn value_text(v: &Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), str::to_string)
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
    /// Its content key (what the report's per-figure cache keys are made of).
    pub key: String,
    /// Its folder in the store.
    pub dir: PathBuf,
}

impl InputInstance {
    /// Reads the instance's table `T`, a contract of the instance's kind (src/schemas/): how a
    /// kind reads another kind's table, so that a renamed column fails to compile in the reader.
    pub fn read<T: Contract>(&self) -> Result<Read<T>, StageError> {
        let table = self.read_table::<T>()?;
        let rows = T::from_table(&table)
            .map_err(|e| StageError::caused_by(format!("{}: table {}", self.id, T::NAME), e))?;
        Ok(Read {
            rows,
            metadata: table.metadata,
        })
    }

    /// Reads the instance's table `T` (a contract of its kind) as stored, unparsed: for a reader
    /// that parses it itself through `T` — the forest, whose metadata is its shape; the report's
    /// loader and the findings, which keep their own error wording or rename values first.
    pub fn read_table<T: Contract>(&self) -> Result<Table, StageError> {
        if !T::KINDS.contains(&self.kind) {
            return Err(StageError::new(format!(
                "{}: a `{}` instance writes no `{}` table (that table is a `{}` kind's; a bug in the reading kind)",
                self.id,
                self.kind,
                T::NAME,
                T::KINDS.join("` or `")
            )));
        }
        // Hash-verified by the store before the stage runs.
        Table::read_parquet(&self.path::<T>())
            .map_err(|e| StageError::caused_by(format!("{}: table {}", self.id, T::NAME), e))
    }

    /// Whether the instance holds table `T` (a report holds the tables of the figures it drew).
    pub fn has<T: Contract>(&self) -> bool {
        self.path::<T>().exists()
    }

    fn path<T: Contract>(&self) -> PathBuf {
        self.dir.join(format!("{}.parquet", T::NAME))
    }

    /// The instance's params read as its kind's params struct.
    pub fn params_as<P: serde::de::DeserializeOwned>(&self) -> Result<P, StageError> {
        let object: serde_json::Map<String, Value> = self.params.clone().into_iter().collect();
        serde_json::from_value(Value::Object(object)).map_err(|e| {
            StageError::new(format!(
                "{}: its params do not read as a `{}` stage's: {e}",
                self.id, self.kind
            ))
        })
    }
}

/// A contract table of an input ([`InputInstance::read`]): its rows, typed, and the table's
/// metadata (provenance, the agent's `param.*`).
#[derive(Debug, Clone)]
pub struct Read<T> {
    pub rows: T,
    pub metadata: Vec<(String, String)>,
}

impl<T> Read<T> {
    /// A metadata value of the table.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// What a running stage instance gets.
pub struct StageContext<'a> {
    pub pipeline: &'a str,
    /// The pipeline file as given on the command line (provenance in reports).
    pub pipeline_file: &'a str,
    pub instance: &'a str,
    pub params: &'a Canonical,
    pub inputs: &'a [InputInstance],
    /// A folder that survives a killed run (for resumable progress); removed when the instance is done.
    pub work_dir: PathBuf,
    /// A folder the kind keeps across its instances for caches below the instance level (the
    /// report's per-figure cache): `<store>/<kind>/.cache`. Stages may only add to it atomically.
    pub cache_dir: PathBuf,
    /// How often to save resumable state into `work_dir` (`run --snapshot-every`).
    pub snapshot_every: std::time::Duration,
    /// Where a kind that trains may write TensorBoard event files as it goes (`run --tensorboard
    /// DIR`, a folder per instance): outside the store, not part of any output.
    pub tensorboard: Option<PathBuf>,
    pub threads: usize,
    pub progress: &'a mut dyn Progress,
}

/// What a stage instance produces.
#[derive(Debug, Default)]
pub struct StageOutput {
    pub tables: Vec<Table>,
    /// Other files (figures, HTML), stored beside the tables.
    pub files: Vec<(String, Vec<u8>)>,
    /// What the user should hear once the instance is stored (the report: which figures it redrew).
    pub notes: Vec<String>,
}

/// A stage failure: what went wrong, and the error that caused it (kept, so the instance's log and
/// the run summary show the whole chain: `what: cause: its cause`).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct StageError {
    pub message: String,
    #[source]
    pub source: Option<Box<dyn std::error::Error + Send + Sync>>,
}

impl StageError {
    pub fn new(message: impl Into<String>) -> StageError {
        StageError {
            message: message.into(),
            source: None,
        }
    }

    /// `message`, caused by `source`.
    pub fn caused_by(
        message: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> StageError {
        StageError {
            message: message.into(),
            source: Some(Box::new(source)),
        }
    }

    /// The message and every cause, `: `-separated.
    pub fn chain(&self) -> String {
        let mut text = self.message.clone();
        let mut cause = std::error::Error::source(self);
        while let Some(c) = cause {
            text.push_str(&format!(": {c}"));
            cause = c.source();
        }
        text
    }
}

/// Checks a stage's tables against its declaration: the same tables, each with the declared
/// columns in the declared order and of the declared types.
pub fn check_outputs(kind: &str, declared: &[TableDecl], out: &StageOutput) -> Result<(), String> {
    let bug = |m: String| {
        Err(format!("stage kind `{kind}` returned {m} (a bug in the kind: its declaration and its run disagree)"))
    };
    for (i, t) in out.tables.iter().enumerate() {
        if !declared.iter().any(|d| d.name == t.name) {
            return bug(format!("an undeclared table `{}`", t.name));
        }
        if out.tables[..i].iter().any(|u| u.name == t.name) {
            return bug(format!("table `{}` twice", t.name));
        }
    }
    for (i, (f, _)) in out.files.iter().enumerate() {
        let clash = f == "meta.json"
            || out
                .tables
                .iter()
                .any(|t| format!("{}.parquet", t.name) == *f)
            || out.files[..i].iter().any(|(g, _)| g == f);
        if clash || f.is_empty() || f.contains(['/', '\\']) || f.starts_with('.') {
            return bug(format!("a file named `{f}` (files need distinct plain names other than meta.json and the tables')"));
        }
    }
    for d in declared {
        let Some(t) = out.tables.iter().find(|t| t.name == d.name) else {
            return bug(format!("no table `{}`", d.name));
        };
        let got: Vec<(&str, ColumnType)> = t
            .columns
            .iter()
            .map(|(n, c)| (n.as_str(), c.column_type()))
            .collect();
        for (name, ty) in &d.columns {
            match got.iter().find(|(n, _)| n == name) {
                None => return bug(format!("table `{}` without its column `{name}`", d.name)),
                Some((_, g)) if g != ty => {
                    return bug(format!(
                        "table `{}` with column `{name}` of type {} (declared {})",
                        d.name,
                        g.arrow_name(),
                        ty.arrow_name()
                    ))
                }
                _ => {}
            }
        }
        if let Some((extra, _)) = got
            .iter()
            .find(|(n, _)| !d.columns.iter().any(|(c, _)| c == n))
        {
            return bug(format!(
                "table `{}` with an undeclared column `{extra}`",
                d.name
            ));
        }
        let order: Vec<&str> = got.iter().map(|(n, _)| *n).collect();
        let want: Vec<&str> = d.columns.iter().map(|(n, _)| *n).collect();
        if order != want {
            return bug(format!(
                "table `{}` with columns in the order {order:?} (declared {want:?})",
                d.name
            ));
        }
    }
    Ok(())
}

/// What a kind knows of its cost on this machine before the store has any history of it.
#[derive(Debug, Clone, PartialEq)]
pub enum Calibration {
    /// Seconds per unit of work measured just now by running the kind's real code on a small
    /// sample; `what` says what ran (shown by `plan`).
    Measured { seconds_per_unit: f64, what: String },
    /// One unit of work costs `units` units of kind `kind` at that kind's default params: a ratio
    /// measured once and documented at the kind (for kinds whose real code is not cheap to sample).
    Relative { kind: &'static str, units: f64 },
    /// Nothing to estimate from.
    Unknown,
}

/// A stage kind as the engine calls it. Write kinds against [`Kind`]; this trait is its
/// object-safe face.
pub trait Stage: Sync {
    /// Name used as `kind:` in pipeline files.
    fn kind(&self) -> &'static str;
    /// Bumped when the kind's outputs change; part of every cache key.
    fn version(&self) -> u32;
    /// One line for `mwm-pipe` help and errors.
    fn about(&self) -> &'static str;
    /// The kinds this stage accepts as inputs (empty = any).
    fn input_kinds(&self) -> &'static [&'static str];
    /// Every param with its type, default and doc.
    fn params(&self) -> Vec<ParamDoc>;
    /// Checks and normalises the params; every param of the kind appears in the result.
    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError>;
    /// Checks resolved params against the resolved params of the instance's inputs, as
    /// `(kind, params)`, when the pipeline is loaded: what can be known before running (a
    /// checkpoint a train run will not save) fails at its YAML location, not hours into a run.
    fn check_inputs(
        &self,
        params: &Canonical,
        inputs: &[(&str, &Canonical)],
    ) -> Result<(), ParamError>;
    /// The tables every instance returns.
    fn outputs(&self) -> Vec<TableDecl>;
    /// Whether the instance's files are published to `reports/<pipeline>/<stage>/`.
    fn publishes(&self) -> bool;
    /// The random seed among the resolved params, recorded in every entry's metadata.
    fn seed(&self, params: &Canonical) -> Option<u64>;
    /// How much work an instance is, as `(class, units)`: rates measured on stored instances of a
    /// class estimate the others (`plan`'s compute estimate, src/pipeline/estimate.rs).
    fn work(&self, params: &Canonical) -> (String, f64);
    /// This machine's seconds per unit of work for the instance's class, for a store without its
    /// history: a short run of the kind's real code, or a documented ratio to another kind.
    /// `plan` caches what it measures (src/pipeline/calibrate.rs).
    fn calibrate(&self, params: &Canonical) -> Result<Calibration, StageError>;
    /// Computes the instance.
    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError>;
}

/// A stage kind with typed params: what a file in `src/stages/` implements (docs/stages.md).
pub trait Kind: Sync {
    /// The params struct (declared with `params_struct!`; `Default` = the paper's values).
    type Params: serde::Serialize + serde::de::DeserializeOwned + Default + Documented;
    const KIND: &'static str;
    /// Bump when the outputs change for the same params and inputs (the version guard test says so).
    const VERSION: u32;
    const ABOUT: &'static str;
    /// The kinds this kind reads (empty = any).
    const INPUT_KINDS: &'static [&'static str] = &[];
    /// Whether instances publish their files to `reports/`.
    const PUBLISHES: bool = false;
    /// The version that enters cache keys: `VERSION`, unless the kind's output also depends on
    /// versioned parts of its own (the report: a digest of `VERSION` and every figure's version).
    fn code_version() -> u32 {
        Self::VERSION
    }
    /// Checks parsed params and writes equivalent values one way (so they give one key).
    fn normalize(params: Self::Params) -> Result<Self::Params, ParamError> {
        Ok(params)
    }
    /// The run's random seed, if it has one.
    fn seed(_params: &Self::Params) -> Option<u64> {
        None
    }
    /// An instance's work as `(class, units)` for compute estimates: by default one unit. A kind
    /// whose instances differ much in cost says how (train: env steps, per network width).
    fn work(_params: &Self::Params) -> (String, f64) {
        (String::new(), 1.0)
    }
    /// How to estimate an instance's seconds per unit of work without this store's history (see
    /// [`Calibration`]); by default nothing to estimate from.
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Unknown)
    }
    /// Checks params against the inputs' resolved params (see [`Stage::check_inputs`]); by default
    /// nothing to check.
    fn check_inputs(
        _params: &Self::Params,
        _inputs: &[(&str, &Canonical)],
    ) -> Result<(), ParamError> {
        Ok(())
    }
    /// The tables every instance returns.
    fn outputs() -> Vec<TableDecl>;
    /// Computes one instance: a pure function of `params` and the input tables.
    fn run(&self, params: &Self::Params, ctx: &mut StageContext)
        -> Result<StageOutput, StageError>;
}

fn typed<K: Kind>(params: &Canonical) -> Result<K::Params, serde_json::Error> {
    let object: serde_json::Map<String, Value> = params.clone().into_iter().collect();
    serde_json::from_value(Value::Object(object))
}

impl<K: Kind> Stage for K {
    fn kind(&self) -> &'static str {
        K::KIND
    }

    fn version(&self) -> u32 {
        K::code_version()
    }

    fn about(&self) -> &'static str {
        K::ABOUT
    }

    fn input_kinds(&self) -> &'static [&'static str] {
        K::INPUT_KINDS
    }

    fn params(&self) -> Vec<ParamDoc> {
        K::Params::docs()
    }

    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError> {
        let object = params.iter().map(|(k, v)| (k.clone(), v.json())).collect();
        let parsed: K::Params = crate::params::from_object(object)?;
        let normal = K::normalize(parsed)?;
        match serde_json::to_value(&normal) {
            Ok(Value::Object(m)) => Ok(m.into_iter().collect()),
            other => Err(ParamError {
                param: String::new(),
                message: format!(
                    "the params of `{}` do not serialise as an object: {other:?}",
                    K::KIND
                ),
                hint: None,
            }),
        }
    }

    fn check_inputs(
        &self,
        params: &Canonical,
        inputs: &[(&str, &Canonical)],
    ) -> Result<(), ParamError> {
        // Params that do not parse back were refused by `resolve` already.
        typed::<K>(params)
            .ok()
            .map_or(Ok(()), |p| K::check_inputs(&p, inputs))
    }

    fn outputs(&self) -> Vec<TableDecl> {
        K::outputs()
    }

    fn publishes(&self) -> bool {
        K::PUBLISHES
    }

    fn seed(&self, params: &Canonical) -> Option<u64> {
        typed::<K>(params).ok().as_ref().and_then(K::seed)
    }

    fn work(&self, params: &Canonical) -> (String, f64) {
        typed::<K>(params)
            .ok()
            .as_ref()
            .map_or((String::new(), 1.0), K::work)
    }

    fn calibrate(&self, params: &Canonical) -> Result<Calibration, StageError> {
        let params = typed::<K>(params)
            .map_err(|e| StageError::caused_by("resolved params do not parse back", e))?;
        K::calibrate(&params)
    }

    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let params = typed::<K>(ctx.params)
            .map_err(|e| StageError::caused_by("resolved params do not parse back", e))?;
        Kind::run(self, &params, ctx)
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

    /// The kinds' names, comma-separated (for hints).
    pub fn names(&self) -> String {
        self.kinds
            .iter()
            .map(|s| s.kind())
            .collect::<Vec<_>>()
            .join(", ")
    }
}
