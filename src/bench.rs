//! Throughput measurements behind `mwm-pipe bench` (speed is reported as a ratio to the reference).

use crate::maze::rng::FastRng;
use crate::maze::{Action, BatchedEnv, EnvConfig, MazeEnv};
use std::time::{Duration, Instant};

/// The reference Python environment's single-core speed on these machines (TORCH_SETUP.md).
pub const REFERENCE_ENV_STEPS_PER_S: f64 = 10_000.0;

/// Single-core environment throughput with uniformly random actions.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EnvBench {
    pub variant: String,
    pub single_env_steps_per_s: f64,
    pub batched_envs: usize,
    pub batched_steps_per_s: f64,
    pub seconds_per_measurement: f64,
    /// `batched_steps_per_s / REFERENCE_ENV_STEPS_PER_S`.
    pub ratio_to_reference: f64,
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
    }
}

/// The authors' Python trainer on these machines (100 envs, batch 1600, one thread; TORCH_SETUP.md).
pub const REFERENCE_TRAIN_STEPS_PER_S: f64 = 3_400.0;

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
    pub ratio_to_reference: f64,
}

/// Times `updates` PPO updates of each of `agents` agents (seeds `seed…seed+agents−1`) trained in
/// lockstep on the calling thread, after one untimed warm-up update each.
pub fn bench_train(
    config: crate::agent::ppo::PpoConfig,
    updates: usize,
    agents: usize,
) -> Result<TrainBench, crate::agent::ppo::ConfigError> {
    let backend = format!("{:?}", config.backend).to_lowercase();
    let batch = config.batch();
    let mut trainers = (0..agents)
        .map(|k| {
            crate::agent::ppo::Trainer::new(crate::agent::ppo::PpoConfig {
                seed: config.seed + k as u32,
                ..config.clone()
            })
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
    })
}
