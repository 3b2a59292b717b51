//! `mwm-pipe gc`.

use super::pipeline::registry;
use anyhow::{Context, Result};
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::store::Store;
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
