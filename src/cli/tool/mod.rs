//! `mwm-pipe tool …`: replays of updates and rollouts recorded from the reference training code;
//! labelling samples and strategy classification of trajectory tables; scores of activation
//! tables. One module per command, beside its arguments.

mod animal;
mod classify;
mod label_merge;
mod label_sheets;
mod replay;
mod score;
mod strategy_eval;

use anyhow::Result;
use clap::Subcommand;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Analyses of single tables (classify trajectories or animal tracks, score activations,
/// evaluate the strategy classifier, labelling sheets) and replays of data recorded from the
/// reference implementation.
#[derive(Subcommand)]
pub enum Command {
    ReplayUpdate(replay::UpdateArgs),
    ReplayRollout(replay::RolloutArgs),
    LabelSheets(label_sheets::Args),
    StrategyEval(strategy_eval::Args),
    LabelMerge(label_merge::Args),
    Classify(classify::Args),
    Score(score::Args),
}

pub fn run(command: Command) -> Result<ExitCode> {
    match command {
        Command::ReplayUpdate(args) => replay::update(args),
        Command::ReplayRollout(args) => replay::rollout(args),
        Command::LabelSheets(args) => label_sheets::run(args),
        Command::StrategyEval(args) => strategy_eval::run(args),
        Command::LabelMerge(args) => label_merge::run(args),
        Command::Classify(args) => classify::run(args),
        Command::Score(args) => score::run(args),
    }
}

fn exit(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// How a path resolves for comparison: canonical if it exists, else its canonical folder plus its
/// name (an output usually does not exist yet), else as given.
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether `a` and `b` are one existing file: same device and inode, so a symlink, a `..` detour
/// or a hard link to the input all count.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses, before anything is read or written, an output (`(flag, path)`) that is one of the
/// inputs or another output. The tools write by renaming a finished file over the target, so
/// `--out` naming the input would replace the data being analysed with its analysis and exit 0.
fn refuse_overwrites(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<()> {
    for (k, &(flag, out)) in outputs.iter().enumerate() {
        if let Some((in_flag, input)) = inputs.iter().find(|(_, i)| same_file(out, i)) {
            anyhow::bail!(
                "{flag} {} is the input {in_flag} {} (both are {}): refusing to overwrite an \
                 input; nothing was written",
                out.display(),
                input.display(),
                resolved(input).display()
            );
        }
        let out_at = resolved(out);
        if let Some((other_flag, other)) = outputs[..k]
            .iter()
            .find(|(_, o)| same_file(out, o) || resolved(o) == out_at)
        {
            anyhow::bail!(
                "{flag} {} and {other_flag} {} are the same file ({}): one would overwrite the \
                 other; nothing was written",
                out.display(),
                other.display(),
                out_at.display()
            );
        }
    }
    Ok(())
}
