//! `mwm-pipe plan | run | exec | status | show | gc | verify`.

use crate::PipelineArgs;
use anyhow::{Context, Result};
use mwm_pipe::pipeline::resources::ExecutorKind;
use mwm_pipe::pipeline::stage::{
    Kind, Registry, Stage, StageContext, StageError, StageOutput, TableDecl,
};
use mwm_pipe::pipeline::store::Check;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
        vec![TableDecl::new(
            "n",
            &[("n", mwm_pipe::table::ColumnType::U64)],
        )]
    }

    fn run(&self, p: &NoopParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
        Ok(StageOutput {
            tables: vec![
                mwm_pipe::table::Table::new("n").with("n", mwm_pipe::table::Column::U64(vec![p.n]))
            ],
            files: vec![],
            ..Default::default()
        })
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

fn load_pipeline(args: &PipelineArgs) -> Result<mwm_pipe::pipeline::Pipeline> {
    let overrides = args
        .set
        .iter()
        .map(|s| {
            s.parse::<mwm_pipe::pipeline::Override>()
                .map_err(anyhow::Error::msg)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(mwm_pipe::pipeline::load_file(
        &args.file,
        &overrides,
        &registry(),
    )?)
}

fn statuses(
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

pub fn plan(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    json: bool,
    executor: Option<ExecutorKind>,
    check: Check,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::plan::Status;
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs, check);
    if executor.unwrap_or(p.executor.kind) == ExecutorKind::Slurm {
        return plan_slurm(&p, dirs, &st, json);
    }
    let count = |l: &str| st.iter().filter(|s| s.label() == l).count();
    let rates = mwm_pipe::pipeline::estimate::measured(&dirs.store, &registry());
    let estimate = mwm_pipe::pipeline::estimate::estimate(&p, &st, &rates);
    if json {
        let instances: Vec<serde_json::Value> = p
            .instances
            .iter()
            .zip(&st)
            .map(|(i, s)| {
                serde_json::json!({
                    "instance": i.id,
                    "stage": p.stages[i.stage].name,
                    "key": i.key,
                    "status": s.label(),
                    "reasons": match s {
                        Status::Stale(r) => r.clone(),
                        Status::Damaged(why) => vec![why.clone()],
                        _ => vec![],
                    },
                })
            })
            .collect();
        let est: Vec<serde_json::Value> = estimate
            .iter()
            .map(|e| {
                serde_json::json!({"kind": e.kind, "instances": e.instances, "seconds": e.seconds, "longest_seconds": e.longest, "unmeasured": e.unmeasured})
            })
            .collect();
        let v = serde_json::json!({
            "pipeline": p.name,
            "instances": instances,
            "totals": {"cached": count("cached"), "missing": count("missing"), "stale": count("stale"), "damaged": count("damaged")},
            "estimate": est,
        });
        println!("{v}");
    } else {
        let mut out = String::new();
        for (i, s) in p.instances.iter().zip(&st) {
            let why = match s {
                Status::Stale(r) => format!("  ({})", r.join("; ")),
                Status::Damaged(why) => format!("  ({why})"),
                _ => String::new(),
            };
            out.push_str(&format!("{:<8} {}{why}\n", s.label(), i.id));
        }
        print!("{out}");
        // The damaged count only when there is one: the line reads as before on a sound store.
        let damaged = match count("damaged") {
            0 => String::new(),
            n => format!(", {n} damaged (`mwm-pipe verify` lists them; `run` recomputes them)"),
        };
        println!(
            "{} instances: {} cached, {} missing, {} stale{damaged}",
            st.len(),
            count("cached"),
            count("missing"),
            count("stale")
        );
        print_estimate(&estimate);
    }
    Ok(ExitCode::SUCCESS)
}

/// The compute estimate under the plan: per kind, then the total and its share per core.
fn print_estimate(estimate: &[mwm_pipe::pipeline::estimate::KindEstimate]) {
    use mwm_pipe::pipeline::estimate::duration;
    if estimate.is_empty() {
        return;
    }
    println!(
        "compute estimate (rates of this store's earlier instances, as they ran on this machine):"
    );
    let width = estimate.iter().map(|e| e.kind.len()).max().unwrap_or(0);
    for e in estimate {
        // A kind with any rate estimates all its instances (estimate::rate_for).
        let time = if e.unmeasured > 0 {
            "no rate: never run on this store".to_string()
        } else {
            format!("{:>14}", duration(e.seconds))
        };
        println!("  {:<width$}  {:>6} instances  {time}", e.kind, e.instances);
    }
    let total: f64 = estimate.iter().map(|e| e.seconds).sum();
    let longest = estimate.iter().map(|e| e.longest).fold(0.0, f64::max);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let spread = total / cores as f64;
    if longest > spread {
        println!(
            "  total {} of instance time; ≈ {} with -j {cores}: the longest instance alone",
            duration(total),
            duration(longest)
        );
    } else {
        println!(
            "  total {} of instance time; ≈ {} with -j {cores} if the instances keep every core busy",
            duration(total),
            duration(spread)
        );
    }
}

/// `plan --executor slurm`: the arrays `run` would submit, stage by stage.
fn plan_slurm(
    p: &mwm_pipe::pipeline::Pipeline,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    st: &[mwm_pipe::pipeline::plan::Status],
    json: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::plan::Status;
    use mwm_pipe::pipeline::slurm;
    let queued = slurm::queued_instances(p, dirs).unwrap_or_else(|e| {
        eprintln!("warning: cannot read the queue ({e}); instances an earlier run submitted are counted as to submit");
        Default::default()
    });
    let todo: Vec<bool> = p
        .instances
        .iter()
        .zip(st)
        .map(|(i, s)| *s != Status::Cached && !queued.contains_key(&i.key))
        .collect();
    let arrays = slurm::plan_arrays(p, &todo);
    let settings = &p.executor.slurm;
    if json {
        let v = serde_json::json!({
            "pipeline": p.name,
            "arrays": arrays,
            "queued": p.instances.iter().filter_map(|i| queued.get(&i.key).map(|j| serde_json::json!({"instance": i.id, "job": j}))).collect::<Vec<_>>(),
            "cached": st.iter().filter(|s| **s == Status::Cached).count(),
            "max_jobs": settings.max_jobs,
        });
        println!("{v}");
        return Ok(ExitCode::SUCCESS);
    }
    for i in &p.instances {
        if let Some(j) = queued.get(&i.key) {
            println!("queued   {} (job {j})", i.id);
        }
    }
    for a in &arrays {
        let after = if a.after.is_empty() {
            "at once".to_string()
        } else {
            format!("once {} are stored", a.after.join(", "))
        };
        println!(
            "{:<16} sbatch --array={} {}  ({} instances, {} tasks; {after})",
            a.stage,
            a.array,
            a.sbatch.join(" "),
            a.instances,
            a.tasks
        );
    }
    let cached = st.iter().filter(|s| **s == Status::Cached).count();
    println!(
        "slurm: {} arrays, {} tasks, {} instances to submit; {} queued already, {cached} cached; at most {} tasks in the queue at once",
        arrays.len(),
        arrays.iter().map(|a| a.tasks).sum::<usize>(),
        arrays.iter().map(|a| a.instances).sum::<usize>(),
        queued.len(),
        settings.max_jobs
    );
    Ok(ExitCode::SUCCESS)
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(path).with_context(|| format!("creating {}", path.display()))?;
    path.canonicalize()
        .with_context(|| format!("resolving {}", path.display()))
}

/// `mwm-pipe report FILE`: the pipeline's report stages from what the store holds; nothing
/// upstream is computed (a report whose inputs are missing is skipped, saying which).
pub fn report(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    quiet: bool,
) -> Result<ExitCode> {
    let p = load_pipeline(args)?;
    let only: Vec<String> = p
        .stages
        .iter()
        .filter(|s| s.kind.publishes())
        .map(|s| s.name.clone())
        .collect();
    if only.is_empty() {
        anyhow::bail!(
            "{}: the pipeline has no report stage (add one of `kind: report`)",
            args.file.display()
        );
    }
    let opts = mwm_pipe::pipeline::exec::RunOptions {
        only,
        upstream: false,
        ..Default::default()
    };
    let mut p = p;
    for note in draw_what_exists(&mut p, dirs) {
        if !quiet {
            eprintln!("{note}");
        }
    }
    run_loaded(p, args, dirs, &opts, quiet, Some(ExecutorKind::Local))
}

/// While a study runs, a report draws from the inputs that exist: each publishing instance keeps
/// the inputs the store holds (and other publishing instances, drawn in the same run), and is
/// keyed anew on them, so a mid-study report is its own store entry and the finished study's
/// report is still computed in full. Returns a note per report that lacks inputs.
fn draw_what_exists(
    p: &mut mwm_pipe::pipeline::Pipeline,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
) -> Vec<String> {
    let store = mwm_pipe::pipeline::store::Store::new(&dirs.store);
    let mut notes = Vec::new();
    // Instances are in dependency order: a publishing instance is drawable when one of its inputs
    // is (so a report with nothing computed is left out of the reports that read it).
    let mut drawable = vec![false; p.instances.len()];
    for i in 0..p.instances.len() {
        let s = &p.stages[p.instances[i].stage];
        if !s.kind.publishes() {
            drawable[i] = store.exists(s.kind.kind(), &p.instances[i].key);
            continue;
        }
        let all = p.instances[i].inputs.len();
        let kept: Vec<usize> = p.instances[i]
            .inputs
            .iter()
            .copied()
            .filter(|&j| drawable[j])
            .collect();
        drawable[i] = !kept.is_empty() || all == 0;
        if kept.len() < all && !kept.is_empty() {
            notes.push(format!(
                "{}: drawing from the {} of its {all} inputs that are computed (the study is not \
                 finished)",
                p.instances[i].id,
                kept.len()
            ));
            p.instances[i].inputs = kept;
        }
    }
    mwm_pipe::pipeline::key::assign_keys(p);
    notes
}

/// `mwm-pipe bench report`.
pub fn bench_report(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    stage: Option<&str>,
    agents: usize,
    json: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::stage::InputInstance;
    let p = load_pipeline(args)?;
    let report = p
        .instances
        .iter()
        .find(|i| {
            let s = &p.stages[i.stage];
            s.kind.publishes() && stage.is_none_or(|n| s.name == n)
        })
        .with_context(|| format!("{}: no report stage to time", args.file.display()))?;
    let store = mwm_pipe::pipeline::store::Store::new(&dirs.store);
    let mut inputs = Vec::new();
    for &j in &report.inputs {
        let inst = &p.instances[j];
        let kind = p.stages[inst.stage].kind.kind();
        if !store.exists(kind, &inst.key) {
            anyhow::bail!(
                "{} is not in the store: `mwm-pipe run {}` first",
                inst.id,
                args.file.display()
            );
        }
        inputs.push(InputInstance {
            stage: p.stages[inst.stage].name.clone(),
            kind,
            id: inst.id.clone(),
            cell: inst.cell.clone(),
            params: inst.params.clone(),
            key: inst.key.clone(),
            dir: store.entry_dir(kind, &inst.key),
        });
    }
    let b = mwm_pipe::bench::bench_report(&inputs, &report.params, agents)
        .map_err(anyhow::Error::msg)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "report of {} agents ({} inputs), {} figures drawn: {:.2} s from scratch, {:.3} s with every figure cached",
            b.agents, b.inputs, b.figures_drawn, b.draw_seconds, b.cached_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn run_pipeline(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    opts: &mwm_pipe::pipeline::exec::RunOptions,
    quiet: bool,
    executor: Option<ExecutorKind>,
) -> Result<ExitCode> {
    run_loaded(load_pipeline(args)?, args, dirs, opts, quiet, executor)
}

fn run_loaded(
    p: mwm_pipe::pipeline::Pipeline,
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    opts: &mwm_pipe::pipeline::exec::RunOptions,
    quiet: bool,
    executor: Option<ExecutorKind>,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Outcome};
    mwm_pipe::agent::set_torch_threads(1);
    let expected = {
        use mwm_pipe::pipeline::estimate;
        let st = statuses(&p, dirs, Check::Sizes);
        let rates = estimate::measured(&dirs.store, &registry());
        p.instances
            .iter()
            .map(|i| i.id.clone())
            .zip(estimate::instance_seconds(&p, &st, &rates))
            .collect()
    };
    let display =
        super::RunDisplay::with_estimate(p.instances.len() as u64, quiet, expected, opts.jobs);
    let summary = match executor.unwrap_or(p.executor.kind) {
        ExecutorKind::Local => exec::run(&p, dirs, opts, &display)?,
        ExecutorKind::Slurm => {
            use mwm_pipe::pipeline::slurm;
            // Jobs start elsewhere: every path they get is absolute.
            let data = absolute(dirs.store.parent().unwrap_or(Path::new("data")))?;
            let reports = absolute(&dirs.reports)?;
            let dirs = mwm_pipe::pipeline::exec::Dirs::under(&data, &reports);
            let job = slurm::JobCommand {
                binary: std::env::current_exe().context("locating the mwm-pipe binary")?,
                file: args
                    .file
                    .canonicalize()
                    .with_context(|| format!("resolving {}", args.file.display()))?,
                data,
                overrides: args.set.clone(),
                cwd: std::env::current_dir().context("reading the working folder")?,
            };
            let sopts = slurm::SlurmOptions {
                only: opts.only.clone(),
                force: opts.force.clone(),
            };
            slurm::run(&p, &dirs, &job, &sopts, &display)?
        }
    };
    display.finish();
    let ran = summary.count(|o| matches!(o, Outcome::Ran { .. }));
    let cached = summary.count(|o| matches!(o, Outcome::Cached));
    let failed = summary.count(|o| matches!(o, Outcome::Failed { .. }));
    let skipped = summary.count(|o| matches!(o, Outcome::Skipped { .. }));
    for (i, o) in &summary.outcomes {
        if let Outcome::Failed { message, log } = o {
            eprintln!(
                "failed: {}: {message}\n  log: {}",
                p.instances[*i].id,
                log.display()
            );
        }
    }
    let skipped_text = if skipped > 0 {
        format!(", {skipped} skipped")
    } else {
        String::new()
    };
    println!(
        "{ran} ran, {cached} cached, {failed} failed{skipped_text} in {:.1} s",
        summary.seconds
    );
    if let Some(why) = &summary.bookkeeping {
        eprintln!(
            "error: the run's records (state.json, manifests, published files) were not all \
             written: {why}"
        );
    }
    Ok(if failed > 0 || summary.bookkeeping.is_some() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// `mwm-pipe exec`: computes the given instances (or line `task` of a Slurm task list) one after
/// the other, as `run` would, without writing manifests (the `run` that submitted them does).
pub fn exec_instances(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    instances: &[String],
    tasks: Option<(&Path, usize)>,
    force: bool,
    jobs: usize,
    snapshot_every: std::time::Duration,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Observer, Outcome};
    let p = load_pipeline(args)?;
    mwm_pipe::agent::set_torch_threads(jobs.max(1));
    let mut wanted: Vec<(String, Option<String>)> =
        instances.iter().map(|i| (i.clone(), None)).collect();
    if let Some((list, task)) = tasks {
        wanted.extend(
            mwm_pipe::pipeline::slurm::task_line(list, task)?
                .into_iter()
                .map(|(i, k)| (i, Some(k))),
        );
    }
    anyhow::ensure!(
        !wanted.is_empty(),
        "nothing to compute: give --instance ID or --tasks FILE --task N"
    );
    let mut picked = Vec::new();
    for (id, key) in &wanted {
        let i = p
            .instances
            .iter()
            .position(|x| x.id == *id)
            .with_context(|| {
                format!(
                    "{}: no instance `{id}` (see `mwm-pipe plan {}`)",
                    p.file, p.file
                )
            })?;
        if let Some(k) = key {
            anyhow::ensure!(
                p.instances[i].key == *k,
                "{id} has key {} in {} now, but was submitted with key {k}: the pipeline file (or a \
                 stage version) changed since; run `mwm-pipe run` again",
                p.instances[i].key,
                p.file
            );
        }
        picked.push(i);
    }
    let display = super::RunDisplay::new(picked.len() as u64, false);
    let mut failed = 0;
    for i in picked {
        let o = exec::execute(&p, dirs, i, force, snapshot_every, None, &display);
        display.finished(&p.instances[i].id, &o);
        match &o {
            Outcome::Cached => println!("cached {}", p.instances[i].id),
            Outcome::Failed { .. } => failed += 1,
            Outcome::Ran { .. } | Outcome::Skipped { .. } => {}
        }
    }
    display.finish();
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

pub fn status(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    check: Check,
) -> Result<ExitCode> {
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs, check);
    println!(
        "{:<20} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "stage", "kind", "cached", "missing", "stale", "damaged"
    );
    for (si, s) in p.stages.iter().enumerate() {
        let mine: Vec<&mwm_pipe::pipeline::plan::Status> = p
            .instances
            .iter()
            .zip(&st)
            .filter(|(i, _)| i.stage == si)
            .map(|(_, s)| s)
            .collect();
        let c = |l: &str| mine.iter().filter(|s| s.label() == l).count();
        println!(
            "{:<20} {:>8} {:>8} {:>8} {:>8} {:>8}",
            s.name,
            s.kind.kind(),
            c("cached"),
            c("missing"),
            c("stale"),
            c("damaged")
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn show(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    stage: &str,
    paths: bool,
    schema: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::store::Store;
    let p = load_pipeline(args)?;
    let si = p
        .stages
        .iter()
        .position(|s| s.name == stage)
        .with_context(|| {
            format!(
                "no stage `{stage}` in {} (stages: {})",
                p.file,
                p.stages
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
    let store = Store::new(&dirs.store);
    let kind = p.stages[si].kind.kind();
    if schema {
        for t in p.stages[si].kind.outputs() {
            let cols: Vec<String> = t
                .columns
                .iter()
                .map(|(n, ty)| format!("{n}: {}", ty.arrow_name()))
                .collect();
            println!("table {}.parquet\t{}", t.name, cols.join(", "));
        }
    }
    for inst in p.instances.iter().filter(|i| i.stage == si) {
        let dir = store.entry_dir(kind, &inst.key);
        let cell: Vec<String> = inst.cell.iter().map(|(a, v)| format!("{a}={v}")).collect();
        let state = if store.exists(kind, &inst.key) {
            dir.display().to_string()
        } else {
            "(not computed)".into()
        };
        println!("{}\t{}\t{}", inst.id, cell.join(","), state);
        if paths && store.exists(kind, &inst.key) {
            let meta: mwm_pipe::pipeline::store::Meta =
                serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json"))?)?;
            for t in &meta.tables {
                println!("\t{}", dir.join(&t.name).display());
            }
        }
    }
    println!(
        "manifest: {}",
        dirs.runs
            .join(&p.name)
            .join(format!("{stage}.parquet"))
            .display()
    );
    Ok(ExitCode::SUCCESS)
}

pub fn gc(
    files: &[PathBuf],
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    dry_run: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::store::Store;
    let files: Vec<PathBuf> = if files.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir("pipelines")
            .context(
                "gc without files reads pipelines/*.yaml, but there is no pipelines/ folder here",
            )?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "yml"))
            .collect();
        v.sort();
        v
    } else {
        files.to_vec()
    };
    let mut referenced = std::collections::BTreeSet::new();
    for f in &files {
        let p = mwm_pipe::pipeline::load_file(f, &[], &registry())?;
        for i in &p.instances {
            referenced.insert((p.stages[i.stage].kind.kind().to_string(), i.key.clone()));
        }
    }
    let store = Store::new(&dirs.store);
    if !dry_run {
        for t in store.sweep() {
            println!(
                "removed {} (a temporary of a process that no longer runs)",
                t.display()
            );
        }
    }
    let mut removed = 0;
    for (kind, key) in store.entries()? {
        if referenced.contains(&(kind.clone(), key.clone())) {
            continue;
        }
        let dir = store.entry_dir(&kind, &key);
        println!(
            "{} {}",
            if dry_run { "would remove" } else { "removed" },
            dir.display()
        );
        if !dry_run {
            let _lock = store.lock(&kind, &key)?;
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        removed += 1;
    }
    println!(
        "{} {removed} unreferenced entries; {} referenced by {} pipeline files",
        if dry_run { "would remove" } else { "removed" },
        referenced.len(),
        files.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// `mwm-pipe verify [FILE…]`: every store entry (or those the files reference) against its
/// `meta.json` hashes, plus, over the whole store, whatever is no entry. Read-only; exit 1 if
/// anything is wrong, naming each item and why.
pub fn verify(files: &[PathBuf], dirs: &mwm_pipe::pipeline::exec::Dirs) -> Result<ExitCode> {
    use mwm_pipe::pipeline::store::{Audit, Store};
    let store = Store::new(&dirs.store);
    let audit = if files.is_empty() {
        let registry = registry();
        let kinds: Vec<&str> = registry.kinds().iter().map(|k| k.kind()).collect();
        store.audit(&kinds, Check::Hashes)?
    } else {
        let mut referenced = std::collections::BTreeSet::new();
        for f in files {
            let p = mwm_pipe::pipeline::load_file(f, &[], &registry())?;
            for i in &p.instances {
                referenced.insert((p.stages[i.stage].kind.kind(), i.key.clone()));
            }
        }
        let mut audit = Audit::default();
        for (kind, key) in referenced {
            // Not computed yet is not damage.
            if store.entry_dir(kind, &key).exists() {
                audit.entries += 1;
                audit
                    .findings
                    .extend(store.inspect(kind, &key, Check::Hashes));
            }
        }
        audit
    };
    for f in &audit.findings {
        println!("{f}");
    }
    let damaged: std::collections::BTreeSet<&Path> = audit
        .findings
        .iter()
        .filter(|f| matches!(f, mwm_pipe::pipeline::store::Finding::Damaged { .. }))
        .map(|f| f.path())
        .collect();
    let stray = audit.findings.len() - damaged.len();
    let scope = if files.is_empty() {
        format!("store {}", dirs.store.display())
    } else {
        format!("entries referenced by {} pipeline files", files.len())
    };
    println!(
        "{scope}: {} entries checked (every file's BLAKE3): {} intact, {} damaged; {stray} stray items",
        audit.entries,
        audit.entries - damaged.len(),
        damaged.len()
    );
    Ok(if audit.findings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `mwm-pipe params [KIND]`: the kinds' params, from their params structs.
pub fn params(kind: Option<&str>) -> Result<ExitCode> {
    let registry = mwm_pipe::stages::REGISTRY;
    let kinds: Vec<_> = match kind {
        Some(k) => vec![registry
            .find(k)
            .with_context(|| format!("unknown stage kind `{k}` (kinds: {})", registry.names()))?],
        None => registry.kinds().to_vec(),
    };
    for (n, s) in kinds.iter().enumerate() {
        if n > 0 {
            println!();
        }
        println!("{} (version {}): {}", s.kind(), s.version(), s.about());
        let docs = s.params();
        let (wn, wt) = docs.iter().fold((4, 4), |(a, b), d| {
            (a.max(d.name.len()), b.max(d.ty.chars().count()))
        });
        for d in docs {
            println!(
                "  {:<wn$}  {:<wt$}  default {:<16}  {}",
                d.name,
                d.ty,
                d.default,
                d.doc,
                wt = wt
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
