//! `mwm-pipe tool replay-update` and `tool replay-rollout`: PPO updates and rollout collections
//! recorded from the reference training code, replayed and compared.

use super::exit;
use anyhow::{Context, Result};
use mwm_pipe::agent::replay::{recorded_revision, replay_rollouts, replay_updates, TOLERANCE};
use mwm_pipe::agent::BackendKind;
use mwm_pipe::maze::Revision;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Replay PPO updates recorded from the reference training code (tests/fixtures/golden-update
/// format): weights, Adam moments, logged losses and returns after each update; exit 0 iff every
/// weight lands within 1e-5.
#[derive(clap::Args)]
pub struct UpdateArgs {
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// native, or tch (libtorch: needs a build with `--features tch`).
    #[arg(long, default_value_t = BackendKind::Native)]
    backend: BackendKind,
}

pub fn update(args: UpdateArgs) -> Result<ExitCode> {
    let UpdateArgs { files, backend } = args;
    // Before any file is read: the build, not a file, is what lacks the backend.
    backend.available()?;
    let (mut k, mut dw, mut dadam, mut dloss, mut ok) = (0usize, 0.0f64, 0.0f64, 0.0f64, true);
    for file in &files {
        let doc = read_json(file)?;
        let replays =
            replay_updates(&doc, backend).with_context(|| format!("{}", file.display()))?;
        for r in replays {
            println!(
                "{} update {:>4}: |Δw| {:.2e}  |Δ adam| {:.2e}  |Δ loss| {:.2e} ({})  |Δ returns| {:.2e}  |Δ forward| {:.2e}  {}",
                file.display(),
                r.update_index,
                r.max_dw,
                r.max_dadam,
                r.max_dloss,
                r.worst_loss,
                r.max_dreturns,
                r.max_dforward,
                if r.ok() { "ok" } else { "MISMATCH" }
            );
            k += 1;
            dw = dw.max(r.max_dw);
            dadam = dadam.max(r.max_dadam);
            dloss = dloss.max(r.max_dloss);
            ok &= r.ok();
        }
    }
    println!("replayed {k} updates, max |Δw| = {dw:.3e}, max |Δ adam| = {dadam:.3e}, max |Δ loss| = {dloss:.3e} (tolerance {TOLERANCE:e} on weights)");
    Ok(exit(ok))
}

/// Replay rollout collections recorded from the reference: envs seeded as recorded, the recorded
/// weights and actions; exit 0 iff observations, rewards, values, log-probs, hidden states and
/// auxiliary targets are within 1e-5 and every mask agrees (each where the recording holds it).
#[derive(clap::Args)]
pub struct RolloutArgs {
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Environment code revision of the recording; by default the one its `source` names
    /// (training-rl-algo → training, none or ppo_aux → ppo_aux).
    #[arg(long)]
    revision: Option<Revision>,
    /// native, or tch (libtorch: needs a build with `--features tch`).
    #[arg(long, default_value_t = BackendKind::Native)]
    backend: BackendKind,
}

/// A compared value with `digits` decimals, `—` where the recording does not hold it.
fn shown(d: Option<f64>, digits: usize) -> String {
    d.map_or_else(|| "—".into(), |d| format!("{d:.digits$e}"))
}

pub fn rollout(args: RolloutArgs) -> Result<ExitCode> {
    let RolloutArgs {
        files,
        revision,
        backend,
    } = args;
    backend.available()?;
    let mut k = 0usize;
    let mut worst = [None::<f64>; 6];
    let mut ok = true;
    for file in &files {
        let doc = read_json(file)?;
        let revision = match revision {
            Some(r) => r,
            None => recorded_revision(&doc).with_context(|| format!("{}", file.display()))?,
        };
        let replays = replay_rollouts(&doc, revision, backend)
            .with_context(|| format!("{}", file.display()))?;
        for r in replays {
            println!(
                "{} rollout {:>4}: |Δobs| {}  |Δreward| {}  |Δvalue| {}  |Δlogp| {}  |Δh| {}  |Δaux| {}  mask mismatches {}  {}",
                file.display(),
                r.update_index,
                shown(r.max_dobs, 2),
                shown(r.max_dreward, 2),
                shown(r.max_dvalue, 2),
                shown(r.max_dlogp, 2),
                shown(r.max_dh, 2),
                shown(r.max_daux, 2),
                r.mask_mismatches.map_or_else(|| "—".into(), |m| m.to_string()),
                if r.ok() { "ok" } else { "MISMATCH" }
            );
            k += 1;
            for (w, d) in worst.iter_mut().zip([
                r.max_dobs,
                r.max_dreward,
                r.max_dvalue,
                r.max_dlogp,
                r.max_dh,
                r.max_daux,
            ]) {
                *w = match (*w, d) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    (a, b) => a.or(b),
                };
            }
            ok &= r.ok();
        }
    }
    let [o, rw, v, l, h, a] = worst.map(|d| shown(d, 3));
    println!("replayed {k} rollouts, max |Δobs| = {o}, max |Δreward| = {rw}, max |Δvalue| = {v}, max |Δlogp| = {l}, max |Δh| = {h}, max |Δaux| = {a} (tolerance {TOLERANCE:e})");
    Ok(exit(ok))
}

fn read_json(file: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", file.display()))
}
