//! `mwm-pipe train`.

use anyhow::{Context, Result};
use mwm_pipe::agent::params::{PpoConfig, TrainParams};
use std::path::PathBuf;
use std::process::ExitCode;

/// Train one agent and write its tables (curve, episodes, checkpoints, obs_rms) as Parquet.
#[derive(clap::Args)]
pub struct Args {
    /// Training parameters, e.g. `--set variant=north_poster --set aux=faced_wall --set seed=3`
    /// (defaults are the paper's; `mwm-pipe params train` lists them all).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Train these seeds in lockstep in this one process, into `OUT/seed=<s>/`.
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<u32>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        set,
        out,
        quiet,
        seeds,
    } = args;
    let mut pairs = Vec::new();
    for kv in &set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set `{kv}`: expected KEY=VALUE"))?;
        pairs.push((k.trim().to_string(), v.to_string()));
    }
    let params = TrainParams::from_pairs(&pairs).map_err(|e| {
        let hint = e.hint.map(|h| format!("\n  hint: {h}")).unwrap_or_default();
        anyhow::anyhow!("--set {}: {}{hint}", e.param, e.message)
    })?;
    let config = params
        .to_config()
        .map_err(|e| anyhow::anyhow!("--set {}: {e}", e.field))?;
    config.params().backend.available()?;
    crate::cli::output::output_folder("--out", &out)?;
    mwm_pipe::agent::set_torch_threads(1);
    if !seeds.is_empty() {
        let configs: Vec<PpoConfig> = seeds
            .iter()
            .map(|&seed| {
                TrainParams {
                    seed,
                    ..config.params().clone()
                }
                .to_config()
                .map_err(|e| anyhow::anyhow!("--seeds {seed}: {e}"))
            })
            .collect::<anyhow::Result<_>>()?;
        let mut progress =
            super::progress::CliProgress::new(&format!("train {} seeds", seeds.len()), quiet);
        let runs = mwm_pipe::agent::run::train_lockstep(&configs, &mut progress)?;
        progress.finish();
        for (seed, run) in seeds.iter().zip(&runs) {
            let dir = out.join(format!("seed={seed}"));
            crate::cli::output::written(run.write(&dir))?;
            let last = mwm_pipe::agent::run::final_mean_length(&run.episodes, 100_000)?;
            println!(
                "seed {seed}: mean episode length over the last 100k steps: {last:.1}; tables in {}",
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut progress =
        super::progress::CliProgress::new(&format!("train seed {}", config.params().seed), quiet);
    let run = mwm_pipe::agent::run::train(&config, &mut progress)?;
    progress.finish();
    crate::cli::output::written(run.write(&out))?;
    let last = mwm_pipe::agent::run::final_mean_length(&run.episodes, 100_000)?;
    println!(
        "trained {} updates ({} env steps) at {:.0} steps/s; mean episode length over the last 100k steps: {:.1}; tables in {}",
        config.updates(),
        config.updates() * config.batch(),
        run.steps_per_s,
        last,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
