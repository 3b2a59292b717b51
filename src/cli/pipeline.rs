//! `mwm-pipe plan | run | status | show | gc`.

use crate::PipelineArgs;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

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
        &mwm_pipe::stages::REGISTRY,
    )?)
}

fn statuses(
    p: &mwm_pipe::pipeline::Pipeline,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
) -> Vec<mwm_pipe::pipeline::plan::Status> {
    use mwm_pipe::pipeline::{plan, store::Store};
    let state = plan::RunState::load(&dirs.runs, &p.name);
    plan::plan(p, &Store::new(&dirs.store), &state)
}

pub fn plan(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    json: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::plan::Status;
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs);
    let count = |l: &str| st.iter().filter(|s| s.label() == l).count();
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
                    "reasons": match s { Status::Stale(r) => r.clone(), _ => vec![] },
                })
            })
            .collect();
        let v = serde_json::json!({
            "pipeline": p.name,
            "instances": instances,
            "totals": {"cached": count("cached"), "missing": count("missing"), "stale": count("stale")},
        });
        println!("{v}");
    } else {
        let mut out = String::new();
        for (i, s) in p.instances.iter().zip(&st) {
            let why = match s {
                Status::Stale(r) => format!("  ({})", r.join("; ")),
                _ => String::new(),
            };
            out.push_str(&format!("{:<8} {}{why}\n", s.label(), i.id));
        }
        print!("{out}");
        println!(
            "{} instances: {} cached, {} missing, {} stale",
            st.len(),
            count("cached"),
            count("missing"),
            count("stale")
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn run_pipeline(
    args: &PipelineArgs,
    dirs: &mwm_pipe::pipeline::exec::Dirs,
    opts: &mwm_pipe::pipeline::exec::RunOptions,
    quiet: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::exec::{self, Outcome};
    let p = load_pipeline(args)?;
    tch::set_num_threads(1);
    let display = super::RunDisplay::new(p.instances.len() as u64, quiet);
    let summary = exec::run(&p, dirs, opts, &display)?;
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
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

pub fn status(args: &PipelineArgs, dirs: &mwm_pipe::pipeline::exec::Dirs) -> Result<ExitCode> {
    let p = load_pipeline(args)?;
    let st = statuses(&p, dirs);
    println!(
        "{:<20} {:>8} {:>8} {:>8} {:>8}",
        "stage", "kind", "cached", "missing", "stale"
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
            "{:<20} {:>8} {:>8} {:>8} {:>8}",
            s.name,
            s.kind.kind(),
            c("cached"),
            c("missing"),
            c("stale")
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
        let p = mwm_pipe::pipeline::load_file(f, &[], &mwm_pipe::stages::REGISTRY)?;
        for i in &p.instances {
            referenced.insert((p.stages[i.stage].kind.kind().to_string(), i.key.clone()));
        }
    }
    let store = Store::new(&dirs.store);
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
