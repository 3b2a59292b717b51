//! `mwm-pipe train`, `mwm-pipe report curves` and `mwm-pipe bench train`.

use anyhow::{bail, Context, Result};
use mwm_pipe::agent::params::TrainParams;
use mwm_pipe::agent::ppo::PpoConfig;
use mwm_pipe::agent::BackendKind;
use std::process::ExitCode;

pub fn train(
    set: &[String],
    out: &std::path::Path,
    quiet: bool,
    seeds: &[u32],
) -> Result<ExitCode> {
    let mut pairs = Vec::new();
    for kv in set {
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
    config.backend.available()?;
    mwm_pipe::agent::set_torch_threads(1);
    if !seeds.is_empty() {
        let configs: Vec<PpoConfig> = seeds
            .iter()
            .map(|&seed| PpoConfig {
                seed,
                ..config.clone()
            })
            .collect();
        let mut progress = super::CliProgress::new(&format!("train {} seeds", seeds.len()), quiet);
        let runs = mwm_pipe::agent::run::train_lockstep(&configs, &mut progress)?;
        progress.finish();
        for (seed, run) in seeds.iter().zip(&runs) {
            let dir = out.join(format!("seed={seed}"));
            run.write(&dir)?;
            let last = mwm_pipe::agent::run::final_mean_length(&run.episodes, 100_000)?;
            println!(
                "seed {seed}: mean episode length over the last 100k steps: {last:.1}; tables in {}",
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut progress = super::CliProgress::new(&format!("train seed {}", config.seed), quiet);
    let run = mwm_pipe::agent::run::train(&config, &mut progress)?;
    progress.finish();
    run.write(out)?;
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

pub fn report_curves(series: &[String], out: &std::path::Path, title: &str) -> Result<ExitCode> {
    use mwm_pipe::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
    use mwm_pipe::table::Table;
    let mut smoothed = Vec::new();
    for spec in series {
        let (label, dirs) = spec
            .split_once('=')
            .with_context(|| format!("--series `{spec}`: expected LABEL=DIR[,DIR…]"))?;
        let mut agents = Vec::new();
        let mut finals = Vec::new();
        for dir in dirs.split(',') {
            let path = std::path::Path::new(dir).join("episodes.parquet");
            let t = Table::read_parquet(&path)?;
            finals.push(mwm_pipe::agent::run::final_mean_length(&t, 100_000)?);
            agents.push(EpisodeSeries {
                steps: t.u64s("env_step")?.iter().map(|&s| s as f64).collect(),
                lengths: t.u32s("length")?.iter().map(|&l| f64::from(l)).collect(),
            });
        }
        let n = finals.len() as f64;
        let mean = finals.iter().sum::<f64>() / n;
        let sd = (finals.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / n).sqrt();
        let each: Vec<String> = finals.iter().map(|f| format!("{f:.1}")).collect();
        println!(
            "{label}: mean episode length over the last 100k steps = {mean:.1} ± {sd:.1} (population SD; runs: {})",
            each.join(", ")
        );
        smoothed.push((
            label.to_string(),
            smooth(&agents, PAPER_ALPHA, PAPER_SPACING),
        ));
    }
    let plotted: Vec<mwm_pipe::report::curves::Series> = smoothed
        .iter()
        .map(|(label, curves)| mwm_pipe::report::curves::Series {
            label,
            curves,
            dashed: false,
        })
        .collect();
    mwm_pipe::report::curves::render(&plotted, title, mwm_pipe::report::curves::SIZE, 14, out)?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

pub fn bench_train(
    backend: BackendKind,
    updates: usize,
    agents: usize,
    aux: &str,
    json: bool,
) -> Result<ExitCode> {
    if updates == 0 || agents == 0 {
        bail!("--updates and --agents must be at least 1");
    }
    backend.available()?;
    let config = PpoConfig {
        backend,
        aux_tasks: mwm_pipe::aux_tasks::parse_condition(aux)?,
        ..PpoConfig::default()
    };
    mwm_pipe::agent::set_torch_threads(1);
    let b = mwm_pipe::bench::bench_train(config, updates, agents)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "train {} backend, batch {}, {} agent(s) in lockstep × {} updates (one core): {:.0} env steps/s — a 3M-step agent in {:.0} s; {:.1}× the authors' Python trainer's {}",
            b.backend,
            b.batch,
            b.agents,
            b.updates,
            b.env_steps_per_s,
            b.seconds_per_3m_steps,
            b.ratio_to_reference,
            mwm_pipe::bench::reference_label(
                b.reference_steps_per_s,
                mwm_pipe::bench::REFERENCE_TRAIN_STEPS_PER_S_AMD_EPYC
            )
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn bench_strategies(
    repeats: usize,
    from: Option<&std::path::Path>,
    json: bool,
) -> Result<ExitCode> {
    mwm_pipe::agent::set_torch_threads(1);
    let b = mwm_pipe::bench::bench_strategies(repeats, from).map_err(anyhow::Error::msg)?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!(
            "rollout-collect, {} checkpoints × 100 evaluation episodes ({} poses, success rate {:.2}): {:.3} s",
            b.rollout_checkpoints, b.rollout_poses, b.success_rate, b.rollout_8x100_seconds
        );
        println!(
            "classify 10,000 episodes (features + forest): {:.3} s (fitting the forest on the labelled set: {:.2} s)",
            b.classify_10k_seconds, b.fit_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}
