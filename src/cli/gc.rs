//! `mwm-pipe gc`.

use super::pipeline::registry;
use anyhow::{Context, Result};
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::store::{Check, Finding, Store};
use std::path::PathBuf;
use std::process::ExitCode;

/// Remove store entries that no pipeline references (files given, or all of pipelines/*.yaml).
#[derive(clap::Args)]
pub struct Args {
    files: Vec<PathBuf>,
    /// Only list what would be removed.
    #[arg(long)]
    dry_run: bool,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let Args { files, dry_run } = args;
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
        if v.is_empty() {
            anyhow::bail!(
                "pipelines/ holds no pipeline file (*.yaml): gc would remove every store entry as \
                 unreferenced; name the pipeline files whose entries to keep (`mwm-pipe gc \
                 FILE.yaml…`); nothing was removed"
            );
        }
        v
    } else {
        files
    };
    let mut referenced = std::collections::BTreeSet::new();
    for f in &files {
        let p = mwm_pipe::pipeline::load_file(f, &[], &registry())?;
        for i in &p.instances {
            referenced.insert((p.stages[i.stage].kind.kind().to_string(), i.key.clone()));
        }
    }
    let store = Store::new(&dirs.store);
    let registry = registry();
    let kinds: Vec<&str> = registry.kinds().iter().map(|k| k.kind()).collect();
    if !dry_run {
        for t in store.sweep() {
            println!(
                "removed {} (a temporary of a process that no longer runs)",
                t.display()
            );
        }
    }
    let mut removed = 0;
    for (kind, key) in store.entries(&kinds)? {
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
    // Folders and files beside the entries are the user's: left, and counted (stray files inside
    // an entry go with it).
    let stray = store
        .audit(&kinds, Check::Sizes)?
        .findings
        .iter()
        .filter(|f| {
            matches!(f, Finding::Stray { path, .. }
                if path.strip_prefix(&store.root).is_ok_and(|r| r.components().count() <= 2))
        })
        .count();
    let kept = if stray > 0 {
        format!("; left {stray} items that are not entries (`mwm-pipe verify` lists them)")
    } else {
        String::new()
    };
    println!(
        "{} {removed} unreferenced entries; {} referenced by {} pipeline files{kept}",
        if dry_run { "would remove" } else { "removed" },
        referenced.len(),
        files.len()
    );
    Ok(ExitCode::SUCCESS)
}
