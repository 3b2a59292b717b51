//! Throughput measurements behind `mwm-pipe bench` (speed is reported as a ratio to the reference).
//!
//! The reference speeds are fixed numbers measured once on [`REFERENCE_CPU`]; on another CPU the
//! reference code runs at another speed (about half on an AMD EPYC), so every ratio holds only for
//! the CPU it names. Each measurement records the CPU it ran on ([`cpu_description`]).

use crate::maze::rng::FastRng;
use crate::maze::{Action, BatchedEnv, EnvConfig, MazeEnv};
use std::time::{Duration, Instant};

/// The CPU the reference speeds below were measured on (a 2-core VM; TORCH_SETUP.md).
pub const REFERENCE_CPU: &str = "Intel Xeon @ 2.00GHz";

/// The reference Python environment's single-core speed on [`REFERENCE_CPU`] (TORCH_SETUP.md).
pub const REFERENCE_ENV_STEPS_PER_S: f64 = 10_000.0;

/// The same reference environment on an AMD EPYC (AVX2+FMA, 2 cores), for the printed caveat.
pub const REFERENCE_ENV_STEPS_PER_S_AMD_EPYC: f64 = 4_700.0;

/// The CPU model (`model name` in /proc/cpuinfo, else "unknown CPU") and the logical cores this
/// process may use, e.g. "Intel(R) Xeon(R) Processor @ 2.00GHz, 2 logical cores". Never fails.
pub fn cpu_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| cpu_model(&text))
        .unwrap_or_else(|| "unknown CPU".to_string());
    match std::thread::available_parallelism() {
        Ok(n) if n.get() == 1 => format!("{model}, 1 logical core"),
        Ok(n) => format!("{model}, {n} logical cores"),
        Err(_) => model,
    }
}

/// The first non-empty `model name` of a /proc/cpuinfo text, inner runs of spaces collapsed.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|line| {
        let (key, value) = line.split_once(':')?;
        let value = value.split_whitespace().collect::<Vec<_>>().join(" ");
        (key.trim() == "model name" && !value.is_empty()).then_some(value)
    })
}

/// `3400.0` → "3,400" (whole numbers with thousands separators).
fn thousands(x: f64) -> String {
    let digits = format!("{:.0}", x.abs());
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if x < 0.0 && digits != "0" {
        out.insert(0, '-');
    }
    out
}

/// How a reference speed is labelled in text output, e.g. "3,400 steps/s measured on Intel Xeon
/// @ 2.00GHz (≈1,800 on AMD EPYC: ratios depend on the CPU)".
pub fn reference_label(steps_per_s: f64, amd_epyc_steps_per_s: f64) -> String {
    format!(
        "{} steps/s measured on {REFERENCE_CPU} (≈{} on AMD EPYC: ratios depend on the CPU)",
        thousands(steps_per_s),
        thousands(amd_epyc_steps_per_s)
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
    /// The CPU this measurement ran on ([`cpu_description`]).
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
        cpu: cpu_description(),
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
    /// The CPU this measurement ran on ([`cpu_description`]).
    pub cpu: String,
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
        reference_steps_per_s: REFERENCE_TRAIN_STEPS_PER_S,
        reference_cpu: REFERENCE_CPU.to_string(),
        cpu: cpu_description(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maze::Variant;

    #[test]
    fn the_cpu_is_described_without_failing() {
        let cpu = cpu_description();
        assert!(!cpu.trim().is_empty());
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Intel(R) Xeon(R)  Processor @ 2.00GHz\n";
        assert_eq!(
            cpu_model(text).as_deref(),
            Some("Intel(R) Xeon(R) Processor @ 2.00GHz")
        );
        assert_eq!(cpu_model("processor\t: 0\nmodel name\t:\n"), None);
        assert_eq!(cpu_model(""), None);
    }

    #[test]
    fn reference_speeds_are_labelled_with_their_cpu() {
        assert_eq!(thousands(3400.0), "3,400");
        assert_eq!(thousands(1_234_567.4), "1,234,567");
        assert_eq!(thousands(999.0), "999");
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
        assert_eq!(v["cpu"].as_str(), Some(cpu_description().as_str()));
        assert!(!v["cpu"].as_str().unwrap().is_empty());
        assert_eq!(v["reference_cpu"].as_str(), Some(REFERENCE_CPU));
        assert_eq!(
            v["reference_steps_per_s"].as_f64(),
            Some(REFERENCE_ENV_STEPS_PER_S)
        );
        assert!(v["ratio_to_reference"].is_number());
    }
}
