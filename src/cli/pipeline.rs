//! What the commands that read a pipeline file share: its arguments, the kinds it may use, loading
//! it, and the status of its instances in the store.

use anyhow::{Context, Result};
use clap::Args;
use mwm_pipe::pipeline::stage::{
    Kind, Registry, Stage, StageContext, StageError, StageOutput, TableDecl,
};
use mwm_pipe::pipeline::store::Check;
use std::path::{Path, PathBuf};

// No doc comment: clap would take it as the help of every command this is flattened into.
#[derive(Args)]
pub struct PipelineArgs {
    /// Pipeline file (YAML).
    pub file: PathBuf,
    /// Override a stage parameter: `--set train.total_steps=1e5`.
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    pub set: Vec<String>,
}

mwm_pipe::params_struct! {
    /// A number to return.
    #[derive(Default)]
    pub struct NoopParams {
        /// Returned as the one row of the table; instances differ by it.
        #[serde(deserialize_with = "mwm_pipe::params::count")]
        pub n: u64,
    }
}

/// `bench-noop`: returns its `n`. It measures executor overhead (scripts/bench-slurm.sh submits
/// 1,000 of them); it exists only when `MWM_PIPE_BENCH_KINDS=1`, so pipelines, `params` and hints
/// never show it otherwise.
struct Noop;

impl Kind for Noop {
    type Params = NoopParams;
    const KIND: &'static str = "bench-noop";
    const VERSION: u32 = 1;
    const ABOUT: &'static str = "benchmark kind: returns its n (only with MWM_PIPE_BENCH_KINDS=1)";

    fn outputs() -> Vec<TableDecl> {
        vec![NoopTable::decl()]
    }

    fn run(&self, p: &NoopParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
        Ok(StageOutput {
            tables: vec![NoopTable { n: vec![p.n] }.into_table()],
            files: vec![],
            ..Default::default()
        })
    }
}

mwm_pipe::table_schema! {
    /// `bench-noop`'s one row: its `n`.
    struct NoopTable = "n" {
        n: u64,
    }
}

/// The stage kinds pipelines may use: the real ones, plus `bench-noop` when
/// `MWM_PIPE_BENCH_KINDS=1` (Slurm jobs inherit the variable from `run`).
pub fn registry() -> Registry {
    static WITH_BENCH: std::sync::OnceLock<Vec<&'static dyn Stage>> = std::sync::OnceLock::new();
    if std::env::var("MWM_PIPE_BENCH_KINDS").is_ok_and(|v| v == "1") {
        let kinds = WITH_BENCH.get_or_init(|| {
            let mut v = mwm_pipe::stages::REGISTRY.kinds().to_vec();
            v.push(&Noop);
            v
        });
        Registry::new(kinds.as_slice())
    } else {
        mwm_pipe::stages::REGISTRY
    }
}

pub fn load_pipeline(args: &PipelineArgs) -> Result<mwm_pipe::pipeline::Pipeline> {
    let overrides = args
        .set
        .iter()
        .map(|s| {
            s.parse::<mwm_pipe::pipeline::Override>()
                .map_err(anyhow::Error::msg)
        })
        .collect::<Result<Vec<_>>>()?;
    let p = mwm_pipe::pipeline::load_file(&args.file, &overrides, &registry())?;
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    Ok(p)
}

pub fn statuses(
    p: &mwm_pipe::pipeline::Pipeline,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    check: Check,
) -> Vec<mwm_pipe::pipeline::plan::Status> {
    use mwm_pipe::pipeline::{plan, store::Store};
    let state = plan::RunState::read(&dirs.runs, &p.name).unwrap_or_else(|why| {
        eprintln!(
            "warning: {why}: the reasons instances are stale are unknown (they show as missing); \
             the next run keeps it as {} and writes a new one",
            plan::RunState::unreadable_path(&dirs.runs, &p.name).display()
        );
        plan::RunState::default()
    });
    plan::plan(p, &Store::new(&dirs.store), &state, check)
}

/// `--verify` of `plan` and `status`: full hashes instead of sizes.
pub fn check_of(verify: bool) -> Check {
    if verify {
        Check::Hashes
    } else {
        Check::Sizes
    }
}

/// `path`, created if missing, as an absolute path.
pub fn absolute(path: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(path).with_context(|| format!("creating {}", path.display()))?;
    path.canonicalize()
        .with_context(|| format!("resolving {}", path.display()))
}

/// The data folder's calibration cache for this CPU (emptied with `recalibrate`); a file that does
/// not read is a warning and measured anew.
pub fn calibration_cache(
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    recalibrate: bool,
) -> mwm_pipe::pipeline::calibrate::Cache {
    use mwm_pipe::pipeline::calibrate::{cpu_key, Cache};
    let (mut cache, problem) = Cache::load(&dirs.calibration(), &cpu_key());
    if let Some(why) = problem {
        eprintln!("warning: {why}");
    }
    if recalibrate {
        cache.clear();
    }
    cache
}

/// Writes what was calibrated; calibrations that failed, and a cache that cannot be written, are
/// warnings (the estimate goes on without them).
pub fn save_calibrations(cache: &mut mwm_pipe::pipeline::calibrate::Cache, failures: &[String]) {
    for f in failures {
        eprintln!("warning: {f}");
    }
    if let Err(why) = cache.save() {
        eprintln!("warning: {why} (the calibration is measured again next time)");
    }
}
