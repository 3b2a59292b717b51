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

use super::output::refuse_overwrites;
use anyhow::Result;
use clap::Subcommand;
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
