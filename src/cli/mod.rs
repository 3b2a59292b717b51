//! Terminal-facing helpers of the binary: progress display.

use indicatif::{ProgressBar, ProgressStyle};
use mwm_pipe::progress::Progress;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress bar on a terminal; a log line every `interval` otherwise (CI logs stay readable).
pub struct CliProgress {
    label: String,
    bar: Option<ProgressBar>,
    last_line: Instant,
    interval: Duration,
    started: Instant,
}

impl CliProgress {
    pub fn new(label: &str, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(0);
            let style = ProgressStyle::with_template(
                "{prefix} [{bar:30}] {human_pos}/{human_len} steps {per_sec} ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            b.set_style(style);
            b.set_prefix(label.to_string());
            b
        });
        CliProgress {
            label: label.to_string(),
            bar,
            last_line: Instant::now(),
            interval: if quiet {
                Duration::MAX
            } else {
                Duration::from_secs(10)
            },
            started: Instant::now(),
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Progress for CliProgress {
    fn advance(&mut self, done: u64, total: u64, note: &str) {
        if let Some(b) = &self.bar {
            b.set_length(total);
            b.set_position(done);
            b.set_message(note.to_string());
        } else if self.last_line.elapsed() >= self.interval {
            self.last_line = Instant::now();
            let rate = done as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
            eprintln!(
                "{}: {done}/{total} steps ({rate:.0} steps/s) {note}",
                self.label
            );
        }
    }
}
