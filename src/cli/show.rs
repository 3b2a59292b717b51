//! `mwm-pipe show`.

use super::pipeline::{load_pipeline, PipelineArgs};
use anyhow::{Context, Result};
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::store::Store;
use std::process::ExitCode;

/// A stage's instances with their matrix values and store folders.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pipeline: PipelineArgs,
    stage: String,
    /// Also print every table file's path.
    #[arg(long)]
    paths: bool,
    /// Also print the stage kind's tables with their column types.
    #[arg(long)]
    schema: bool,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let Args {
        pipeline,
        stage,
        paths,
        schema,
    } = args;
    let p = load_pipeline(&pipeline)?;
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
