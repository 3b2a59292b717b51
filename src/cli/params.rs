//! `mwm-pipe params`.

use anyhow::{Context, Result};
use std::process::ExitCode;

/// Every parameter of a stage kind (or of all kinds): type, default and what it does.
#[derive(clap::Args)]
pub struct Args {
    /// A stage kind, e.g. train or checkpoint; none = every kind.
    kind: Option<String>,
}

/// `mwm-pipe params [KIND]`: the kinds' params, from their params structs.
pub fn run(args: Args) -> Result<ExitCode> {
    let registry = mwm_pipe::stages::REGISTRY;
    let kinds: Vec<_> = match args.kind.as_deref() {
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
