//! `mwm-pipe env …` and `mwm-pipe bench env`.

use crate::RenderArgs;
use anyhow::{bail, Context, Result};
use mwm_pipe::maze::replay::{read_trace_file, replay_episode};
use mwm_pipe::maze::{EnvConfig, Pose, Revision, Variant};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

pub fn replay(files: &[PathBuf], revision: Revision, tolerance: f64) -> Result<ExitCode> {
    let (mut episodes, mut steps, mut mismatches, mut max_abs) = (0usize, 0usize, 0usize, 0.0f64);
    for file in files {
        for ep in read_trace_file(file)? {
            let r = replay_episode(&ep, revision, tolerance);
            println!(
                "{}:{} {:<26} steps {:>3}  max|Δ| obs {:.2e} reward {:.2e} pose {:.2e} aux {:.2e}  mismatches {}{}",
                file.display(),
                r.line,
                r.variant.name(),
                r.steps,
                r.max_obs,
                r.max_reward,
                r.max_pose,
                r.max_aux,
                r.mismatches,
                r.first_mismatch.as_deref().map(|m| format!(" (first: {m})")).unwrap_or_default()
            );
            episodes += 1;
            steps += r.steps;
            mismatches += r.mismatches;
            max_abs = max_abs.max(r.max_abs());
        }
    }
    println!("replayed {episodes} episodes, {steps} steps, max |Δ| = {max_abs:.3e}, mismatches = {mismatches}");
    Ok(if mismatches == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

pub fn render(args: &RenderArgs) -> Result<ExitCode> {
    for (v, name) in [(args.x, "--x"), (args.y, "--y")] {
        if !(2.0..=298.0).contains(&v) {
            bail!("{name} {v} is outside the reachable arena [2, 298]");
        }
    }
    if !args.theta.is_finite() {
        bail!("--theta must be a finite angle in radians");
    }
    let pose = Pose {
        x: args.x,
        y: args.y,
        theta: args.theta,
    };
    mwm_pipe::report::arena::render(args.variant, pose, &args.out)
        .with_context(|| format!("rendering {}", args.variant))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

pub fn bench_env(variant: Variant, envs: usize, seconds: f64, json: bool) -> Result<ExitCode> {
    if envs == 0 {
        bail!("--envs must be at least 1");
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be a positive number");
    }
    let b = mwm_pipe::bench::bench_env(
        EnvConfig::new(variant.layout()),
        variant.name(),
        envs,
        Duration::from_secs_f64(seconds),
    );
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!("CPU: {}", b.cpu);
        println!("env {} (one core, random actions)", b.variant);
        println!(
            "  1 env:          {:>12.0} steps/s",
            b.single_env_steps_per_s
        );
        println!(
            "  {} batched envs: {:>12.0} steps/s = {:.0}× the reference Python env's {}",
            b.batched_envs,
            b.batched_steps_per_s,
            b.ratio_to_reference,
            mwm_pipe::bench::reference_label(
                b.reference_steps_per_s,
                mwm_pipe::bench::REFERENCE_ENV_STEPS_PER_S_AMD_EPYC
            )
        );
    }
    Ok(ExitCode::SUCCESS)
}
