//! Throughput measurements behind `mwm-pipe bench` (speed is reported as a ratio to the reference).
//!
//! The reference speeds are fixed numbers measured once on [`REFERENCE_CPU`]; on another CPU the
//! reference code runs at another speed (about half on an AMD EPYC), so every ratio holds only for
//! the CPU it names. Each measurement records the CPU it ran on ([`crate::machine::cpu_description`]).

use crate::envs::BatchedEnv;
use crate::maze::rng::FastRng;
use crate::maze::{Action, EnvConfig, MazeEnv};
use std::time::{Duration, Instant};

/// The CPU the reference speeds below were measured on (a 2-core VM; TORCH_SETUP.md).
pub const REFERENCE_CPU: &str = "Intel Xeon @ 2.00GHz";

/// The reference Python environment's single-core speed on [`REFERENCE_CPU`] (TORCH_SETUP.md).
pub const REFERENCE_ENV_STEPS_PER_S: f64 = 10_000.0;

/// The same reference environment on an AMD EPYC (AVX2+FMA, 2 cores), for the printed caveat.
pub const REFERENCE_ENV_STEPS_PER_S_AMD_EPYC: f64 = 4_700.0;

/// How a reference speed is labelled in text output, e.g. "3,400 steps/s measured on Intel Xeon
/// @ 2.00GHz (≈1,800 on AMD EPYC: ratios depend on the CPU)".
pub fn reference_label(steps_per_s: f64, amd_epyc_steps_per_s: f64) -> String {
    format!(
        "{} steps/s measured on {REFERENCE_CPU} (≈{} on AMD EPYC: ratios depend on the CPU)",
        crate::pipeline::estimate::thousands(steps_per_s),
        crate::pipeline::estimate::thousands(amd_epyc_steps_per_s)
    )
}

/// Single-core environment throughput with uniformly random actions.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EnvBench {
    pub variant: String,
    pub single_env_steps_per_s: f64,
    pub batched_envs: usize,
    pub batched_steps_per_s: f64,
    pub seconds_per_measurement: f64,
    /// `batched_steps_per_s / reference_steps_per_s`: holds for `reference_cpu` only.
    pub ratio_to_reference: f64,
    /// [`REFERENCE_ENV_STEPS_PER_S`].
    pub reference_steps_per_s: f64,
    /// The CPU the reference speed was measured on ([`REFERENCE_CPU`]).
    pub reference_cpu: String,
    /// The CPU this measurement ran on ([`crate::machine::cpu_description`]).
    pub cpu: String,
}

fn measure(min: Duration, mut chunk: impl FnMut() -> u64) -> f64 {
    // One untimed chunk warms caches and branch predictors.
    chunk();
    let start = Instant::now();
    let mut steps = 0u64;
    while start.elapsed() < min {
        steps += chunk();
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

/// Steps per second of one env, and of a batch of `batched_envs` envs stepped together.
pub fn bench_env(config: EnvConfig, variant: &str, batched_envs: usize, min: Duration) -> EnvBench {
    let mut rng = FastRng::new(1);
    let mut env = MazeEnv::new(config, 0);
    env.reset();
    let single = measure(min, || {
        for _ in 0..10_000 {
            let a = Action::ALL[rng.below(4) as usize];
            if env.step(a).done {
                env.reset();
            }
        }
        10_000
    });
    let mut batch = BatchedEnv::new(config, batched_envs, 0, &[])
        .unwrap_or_else(|_| unreachable!("no aux tasks"));
    let mut actions = vec![Action::Nothing; batched_envs];
    let batched = measure(min, || {
        for _ in 0..100 {
            for a in actions.iter_mut() {
                *a = Action::ALL[rng.below(4) as usize];
            }
            batch.step(&actions);
        }
        100 * batched_envs as u64
    });
    EnvBench {
        variant: variant.to_string(),
        single_env_steps_per_s: single,
        batched_envs,
        batched_steps_per_s: batched,
        seconds_per_measurement: min.as_secs_f64(),
        ratio_to_reference: batched / REFERENCE_ENV_STEPS_PER_S,
        reference_steps_per_s: REFERENCE_ENV_STEPS_PER_S,
        reference_cpu: REFERENCE_CPU.to_string(),
        cpu: crate::machine::cpu_description(),
    }
}

/// The authors' Python trainer on [`REFERENCE_CPU`] (100 envs, batch 1600, one thread;
/// TORCH_SETUP.md).
pub const REFERENCE_TRAIN_STEPS_PER_S: f64 = 3_400.0;

/// The same reference trainer on an AMD EPYC (AVX2+FMA, 2 cores), for the printed caveat.
pub const REFERENCE_TRAIN_STEPS_PER_S_AMD_EPYC: f64 = 1_800.0;

/// Single-core training throughput (env steps per second, environment and updates included).
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrainBench {
    pub backend: String,
    pub batch: usize,
    /// Agents trained in lockstep in the one process.
    pub agents: usize,
    pub updates: usize,
    /// All agents together.
    pub env_steps_per_s: f64,
    /// Seconds a 3M-step agent would take at the per-agent share of that speed.
    pub seconds_per_3m_steps: f64,
    /// `env_steps_per_s / reference_steps_per_s`: holds for `reference_cpu` only.
    pub ratio_to_reference: f64,
    /// [`REFERENCE_TRAIN_STEPS_PER_S`].
    pub reference_steps_per_s: f64,
    /// The CPU the reference speed was measured on ([`REFERENCE_CPU`]).
    pub reference_cpu: String,
    /// The CPU this measurement ran on ([`crate::machine::cpu_description`]).
    pub cpu: String,
}

/// Times `updates` PPO updates of each of `agents` agents (seeds `seed…seed+agents−1`) trained in
/// lockstep on the calling thread, after one untimed warm-up update each.
pub fn bench_train(
    config: crate::agent::params::PpoConfig,
    updates: usize,
    agents: usize,
) -> Result<TrainBench, crate::agent::params::ConfigError> {
    let backend = format!("{:?}", config.params().backend).to_lowercase();
    let batch = config.batch();
    let mut trainers = (0..agents)
        .map(|k| {
            let params = crate::agent::params::TrainParams {
                seed: config.params().seed + k as u32,
                ..config.params().clone()
            };
            crate::agent::ppo::Trainer::new(params.to_config()?)
        })
        .collect::<Result<Vec<_>, _>>()?;
    for t in trainers.iter_mut() {
        t.train_update();
    }
    let start = Instant::now();
    for _ in 0..updates {
        for t in trainers.iter_mut() {
            t.train_update();
        }
    }
    let rate = (agents * updates * batch) as f64 / start.elapsed().as_secs_f64();
    Ok(TrainBench {
        backend,
        batch,
        agents,
        updates,
        env_steps_per_s: rate,
        seconds_per_3m_steps: 3e6 * agents as f64 / rate,
        ratio_to_reference: rate / REFERENCE_TRAIN_STEPS_PER_S,
        reference_steps_per_s: REFERENCE_TRAIN_STEPS_PER_S,
        reference_cpu: REFERENCE_CPU.to_string(),
        cpu: crate::machine::cpu_description(),
    })
}

/// Speed of the strategy analysis: collecting evaluation episodes and classifying them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StrategyBench {
    /// Seconds to collect 8 checkpoints × 100 evaluation episodes (one core, native backend).
    pub rollout_8x100_seconds: f64,
    /// Checkpoints collected (8 unless `--from` holds fewer).
    pub rollout_checkpoints: usize,
    /// Poses recorded over all of them (episode lengths + starts).
    pub rollout_poses: usize,
    /// Seconds to classify 10,000 episodes with the default method (features + forest).
    pub classify_10k_seconds: f64,
    /// Seconds to fit the forest on the shipped labelled set.
    pub fit_seconds: f64,
    /// Success rate over the episodes timed (an untrained policy runs most episodes to the time
    /// limit: the slow case).
    pub success_rate: f64,
    pub cpu: String,
}

/// Times [`crate::agent::evaluate::collect`] over 8 checkpoints × the 100 evaluation starts —
/// the first 8 of the store entry `from` (a train or checkpoint instance), else a barely trained
/// agent's (most episodes run all 202 steps: the slow case) — and the default classifier on 10,000
/// of those episodes; each the best of `repeats`.
pub fn bench_strategies(
    repeats: usize,
    from: Option<&std::path::Path>,
) -> Result<StrategyBench, String> {
    use crate::agent::policy::{ActionMode, Policy};
    use crate::analysis::classify::LabelledSet;
    use crate::analysis::model::{Method, Model};
    use crate::analysis::strategy::features;
    use crate::analysis::trajectory::Episode;
    let config = crate::agent::params::TrainParams {
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16,
        ..crate::agent::params::TrainParams::default()
    }
    .to_config()
    .map_err(|e| e.to_string())?;
    // The checkpoints timed: a train/checkpoint store entry's (its first 8), or one barely trained.
    let (ck, rms, updates) = match from {
        Some(dir) => {
            let read = |n: &str| {
                crate::table::Table::read_parquet(&dir.join(format!("{n}.parquet")))
                    .map_err(|e| e.to_string())
            };
            let (ck, rms) = (read("checkpoints")?, read("obs_rms")?);
            let mut u = rms.u64s("update").map_err(|e| e.to_string())?.clone();
            u.dedup();
            u.truncate(8);
            (ck, rms, u)
        }
        None => {
            let run = crate::agent::run::train(&config, &mut crate::progress::Silent)
                .map_err(|e| e.to_string())?;
            (run.checkpoints, run.obs_rms, vec![0; 8])
        }
    };
    let mut policies = updates
        .iter()
        .map(|&u| Policy::load(&ck, &rms, u, crate::agent::BackendKind::Native))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let starts = crate::maze::starts::StartSet::Evaluation.generate();
    let env = config.env_config();
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let mut all = Vec::new();
        for (k, policy) in policies.iter_mut().enumerate() {
            all.push(crate::agent::evaluate::collect(
                policy,
                env,
                &starts,
                ActionMode::Deterministic,
                k as u64,
            ));
        }
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(all);
    }
    let rollouts = last.unwrap_or_default();
    let eps: usize = rollouts.iter().map(|r| r.success.len()).sum();
    let success_rate = rollouts
        .iter()
        .flat_map(|r| &r.success)
        .filter(|&&s| s)
        .count() as f64
        / eps as f64;
    let poses: usize = rollouts.iter().map(|r| r.t.len()).sum();
    let mut episodes: Vec<Episode> = Vec::new();
    for r in &rollouts {
        for k in 0..r.lengths.len() {
            let rows: Vec<usize> = (0..r.t.len())
                .filter(|&i| r.episode[i] as usize == k)
                .collect();
            episodes.push(Episode {
                episode: episodes.len() as i64,
                x: rows.iter().map(|&i| r.x[i]).collect(),
                y: rows.iter().map(|&i| r.y[i]).collect(),
                heading: rows.iter().map(|&i| r.heading[i]).collect(),
                action: rows.iter().map(|&i| r.action[i].map(i64::from)).collect(),
                success: r.success[k],
            });
        }
    }
    let many: Vec<Episode> = episodes.iter().cycle().take(10_000).cloned().collect();
    let set = LabelledSet::shipped().map_err(|e| e.to_string())?;
    let t = Instant::now();
    let fs: Vec<_> = set.episodes.iter().map(features).collect();
    let model = Model::fit(
        Method::Forest,
        &fs,
        &set.labels,
        &crate::analysis::forest::ForestParams::default(),
    )
    .map_err(|e| e.to_string())?;
    let fit_seconds = t.elapsed().as_secs_f64();
    let mut classify = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let labels = model.classify(&many);
        classify = classify.min(t.elapsed().as_secs_f64());
        assert_eq!(labels.len(), many.len());
    }
    Ok(StrategyBench {
        rollout_8x100_seconds: best,
        rollout_checkpoints: rollouts.len(),
        rollout_poses: poses,
        classify_10k_seconds: classify,
        fit_seconds,
        success_rate,
        cpu: crate::machine::cpu_description(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maze::Variant;

    #[test]
    fn reference_speeds_are_labelled_with_their_cpu() {
        assert_eq!(crate::pipeline::estimate::thousands(3400.0), "3,400");
        assert_eq!(
            crate::pipeline::estimate::thousands(1_234_567.4),
            "1,234,567"
        );
        assert_eq!(crate::pipeline::estimate::thousands(999.0), "999");
        assert_eq!(
            reference_label(REFERENCE_TRAIN_STEPS_PER_S, REFERENCE_TRAIN_STEPS_PER_S_AMD_EPYC),
            "3,400 steps/s measured on Intel Xeon @ 2.00GHz (≈1,800 on AMD EPYC: ratios depend on the CPU)"
        );
    }

    #[test]
    fn env_bench_json_names_the_cpu_and_the_reference() {
        let v = Variant::FourWallColours;
        let b = bench_env(
            EnvConfig::new(v.layout()),
            v.name(),
            4,
            Duration::from_millis(20),
        );
        let v: serde_json::Value = serde_json::to_value(&b).unwrap();
        assert_eq!(
            v["cpu"].as_str(),
            Some(crate::machine::cpu_description().as_str())
        );
        assert!(!v["cpu"].as_str().unwrap().is_empty());
        assert_eq!(v["reference_cpu"].as_str(), Some(REFERENCE_CPU));
        assert_eq!(
            v["reference_steps_per_s"].as_f64(),
            Some(REFERENCE_ENV_STEPS_PER_S)
        );
        assert!(v["ratio_to_reference"].is_number());
    }
}

/// Speed of the report: every figure drawn from scratch, and every figure from the figure cache.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReportBench {
    /// Train inputs (agents) after replication.
    pub agents: usize,
    /// All report inputs after replication.
    pub inputs: usize,
    /// Figures drawn (not skipped).
    pub figures_drawn: usize,
    /// Seconds for the report with an empty figure cache (every figure read and drawn).
    pub draw_seconds: f64,
    /// Seconds for the same report with every figure cached (what a restyle of another figure
    /// costs for these ones).
    pub cached_seconds: f64,
    pub cpu: String,
}

/// Times the report stage over `base` (report inputs that exist in the store) replicated until at
/// least `agents` train inputs: each replica gets its own id and key, so every figure reads and
/// draws all of them. One thread, as the report stage runs.
pub fn bench_report(
    base: &[crate::pipeline::stage::InputInstance],
    params: &crate::pipeline::stage::Canonical,
    agents: usize,
) -> Result<ReportBench, String> {
    let per = base.iter().filter(|i| i.kind == "train").count().max(1);
    let copies = agents.div_ceil(per).max(1);
    let mut inputs = Vec::with_capacity(base.len() * copies);
    for k in 0..copies {
        for i in base {
            let mut r = i.clone();
            r.id = format!("{}#{k}", i.id);
            r.key = format!("{}{k}", i.key);
            inputs.push(r);
        }
    }
    let kind = crate::stages::REGISTRY
        .find("report")
        .ok_or("no report kind in the registry")?;
    let tmp = std::env::temp_dir().join(format!("mwm-bench-report-{}", std::process::id()));
    let run = |inputs: &[crate::pipeline::stage::InputInstance]| {
        let start = Instant::now();
        let mut progress = crate::progress::Silent;
        let mut ctx = crate::pipeline::stage::StageContext {
            pipeline: "bench",
            pipeline_file: "bench",
            instance: "report",
            params,
            inputs,
            work_dir: tmp.join("work"),
            cache_dir: tmp.join("cache"),
            snapshot_every: Duration::from_secs(3600),
            tensorboard: None,
            threads: 1,
            progress: &mut progress,
        };
        let out = kind.run(&mut ctx).map_err(|e| e.chain())?;
        Ok::<_, String>((start.elapsed().as_secs_f64(), out))
    };
    let _ = std::fs::remove_dir_all(&tmp);
    let cold = run(&inputs);
    let warm = run(&inputs);
    let _ = std::fs::remove_dir_all(&tmp);
    let ((draw_seconds, out), (cached_seconds, _)) = (cold?, warm?);
    let figures = out
        .tables
        .iter()
        .find(|t| t.name == "figures")
        .ok_or("the report returned no figures table")?;
    let drawn = figures
        .strs("status")
        .map_err(|e| e.to_string())?
        .iter()
        .filter(|s| *s == "drawn")
        .count();
    Ok(ReportBench {
        agents: inputs.iter().filter(|i| i.kind == "train").count(),
        inputs: inputs.len(),
        figures_drawn: drawn,
        draw_seconds,
        cached_seconds,
        cpu: crate::machine::cpu_description(),
    })
}
