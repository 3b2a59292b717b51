//! `mwm-pipe verify`.

use super::pipeline::registry;
use anyhow::Result;
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::store::{Audit, Check, Store};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Check every store entry (or those the pipeline files reference) against the sizes and
/// BLAKE3 hashes its meta.json records, and list what in the store is no entry; changes
/// nothing; exit 1 naming each damaged entry or stray item and why.
#[derive(clap::Args)]
pub struct Args {
    /// Pipeline files whose entries to check; none: the whole store.
    files: Vec<PathBuf>,
}

/// `mwm-pipe verify [FILE…]`: every store entry (or those the files reference) against its
/// `meta.json` hashes, plus, over the whole store, whatever is no entry. Read-only; exit 1 if
/// anything is wrong, naming each item and why.
pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let files = &args.files;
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
