//! The `mwm-pipe` command line: the global flags and the command table. Each command's arguments
//! are defined once, in its own module beside the `run` that uses them (as cargo's commands are);
//! [`progress`] is the display they share.

pub mod bench;
pub mod env;
pub mod exec;
pub mod gc;
pub mod output;
pub mod params;
pub mod pipeline;
pub mod plan;
pub mod progress;
pub mod report;
pub mod run;
pub mod show;
pub mod status;
pub mod tool;
pub mod train;
pub mod verify;

use anyhow::Result;
use clap::{Parser, Subcommand};
use mwm_pipe::pipeline::exec::Dirs;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "mwm-pipe",
    version,
    about = "Reproduce and extend the Morris Water Maze auxiliary-task RL study from one YAML file"
)]
pub struct Cli {
    /// Data folder (store and run manifests).
    #[arg(long, global = true, default_value = "data", env = "MWM_PIPE_DATA")]
    data: PathBuf,
    /// Where report stages publish figures and index.html.
    #[arg(
        long,
        global = true,
        default_value = "reports",
        env = "MWM_PIPE_REPORTS"
    )]
    reports: PathBuf,
    #[command(subcommand)]
    command: Command,
}

// No doc comments here: each command's help is the doc comment of its arguments (or, for a group,
// of its command enum) in its module.
#[derive(Subcommand)]
enum Command {
    Plan(plan::Args),
    Run(run::Args),
    Exec(exec::Args),
    Status(status::Args),
    Show(show::Args),
    Params(params::Args),
    Gc(gc::Args),
    Verify(verify::Args),
    #[command(subcommand)]
    Env(env::Command),
    Train(train::Args),
    Report(report::Args),
    #[command(subcommand)]
    Bench(bench::Command),
    #[command(subcommand)]
    Tool(tool::Command),
}

impl Cli {
    pub fn run(self) -> Result<ExitCode> {
        let dirs = Dirs::under(&self.data, &self.reports);
        match self.command {
            Command::Plan(args) => plan::run(args, &dirs),
            Command::Run(args) => run::run(args, &dirs),
            Command::Exec(args) => exec::run(args, &dirs),
            Command::Status(args) => status::run(args, &dirs),
            Command::Show(args) => show::run(args, &dirs),
            Command::Params(args) => params::run(args),
            Command::Gc(args) => gc::run(args, &dirs),
            Command::Verify(args) => verify::run(args, &dirs),
            Command::Env(command) => env::run(command),
            Command::Train(args) => train::run(args),
            Command::Report(args) => report::run(args, &dirs),
            Command::Bench(command) => bench::run(command, &dirs),
            Command::Tool(command) => tool::run(command),
        }
    }
}
