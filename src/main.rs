//! `mwm-pipe` command line: parses the arguments, runs the command ([`cli`] holds each one beside
//! its arguments), prints an error and exits 2 if it fails.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of stdout goes away (`mwm-pipe plan … | head`).
    // SAFETY: resetting a signal disposition to its default at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // SIGINT / SIGTERM: remove this process's temporaries and exit 130 / 143 (before any thread).
    if let Err(e) = mwm_pipe::interrupt::install() {
        eprintln!("warning: cannot install the SIGINT/SIGTERM handlers: {e}");
    }
    match cli::Cli::parse().run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            // Good input whose output could not be written (a full disk) is 1, as in `run`.
            if e.chain().any(|c| c.is::<cli::output::WriteFailed>()) {
                ExitCode::from(1)
            } else {
                ExitCode::from(2)
            }
        }
    }
}
