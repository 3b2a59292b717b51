//! The progress display of `run`, `exec`, `report` and `train`: bars on a terminal, periodic
//! lines otherwise.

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
                "{prefix} [{bar:30}] {human_pos}/{human_len} steps {per_sec:0} ETA {eta} {msg}",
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

    fn warn(&mut self, message: &str) {
        match &self.bar {
            Some(b) => b.println(format!("warning: {}: {message}", self.label)),
            None => eprintln!("warning: {}: {message}", self.label),
        }
    }
}

/// Progress of a pipeline run: one bar per running instance plus an overall bar on a terminal;
/// plain lines (start, finish, periodic progress) otherwise.
pub struct RunDisplay {
    multi: Option<indicatif::MultiProgress>,
    overall: Option<ProgressBar>,
    quiet: bool,
    study: std::sync::Mutex<Study>,
}

/// Study-level progress: instances finished of all, and the estimated seconds of those left (from
/// `plan`'s rates; instances of kinds never run on this store add nothing, and say so).
struct Study {
    done: u64,
    total: u64,
    jobs: usize,
    left: std::collections::HashMap<String, Option<f64>>,
}

impl Study {
    fn finish(&mut self, id: &str) -> String {
        self.done += 1;
        self.left.remove(id);
        let seconds: f64 = self.left.values().flatten().sum();
        let unknown = self.left.values().filter(|v| v.is_none()).count();
        let eta = mwm_pipe::pipeline::estimate::duration(seconds / self.jobs.max(1) as f64);
        let more = if unknown > 0 {
            format!(" + {unknown} unmeasured")
        } else {
            String::new()
        };
        format!(
            "[{}/{} instances, ETA ≈ {eta}{more}]",
            self.done, self.total
        )
    }
}

impl RunDisplay {
    /// `expected`: per instance id, its estimated seconds (None: no rate); `jobs`: workers.
    pub fn with_estimate(
        total: u64,
        quiet: bool,
        expected: Vec<(String, Option<f64>)>,
        jobs: usize,
    ) -> Self {
        let d = RunDisplay::new(total, quiet);
        if let Ok(mut s) = d.study.lock() {
            s.jobs = jobs;
            s.left = expected.into_iter().collect();
        }
        d
    }

    pub fn new(total: u64, quiet: bool) -> Self {
        let tty = !quiet && std::io::stderr().is_terminal();
        let multi = tty.then(indicatif::MultiProgress::new);
        let overall = multi.as_ref().map(|m| {
            let b = m.add(ProgressBar::new(total));
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix:>12} [{bar:30}] {pos}/{len} instances {elapsed} {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b.set_prefix("pipeline");
            b
        });
        RunDisplay {
            multi,
            overall,
            quiet,
            study: std::sync::Mutex::new(Study {
                done: 0,
                total,
                jobs: 1,
                left: std::collections::HashMap::new(),
            }),
        }
    }

    pub fn finish(&self) {
        if let Some(o) = &self.overall {
            o.finish_and_clear();
        }
    }

    fn line(&self, text: String) {
        match &self.multi {
            Some(m) => {
                let _ = m.println(text);
            }
            None if !self.quiet => eprintln!("{text}"),
            None => {}
        }
    }
}

struct InstanceBar {
    id: String,
    bar: ProgressBar,
}

impl Progress for InstanceBar {
    fn advance(&mut self, done: u64, total: u64, note: &str) {
        self.bar.set_length(total);
        self.bar.set_position(done);
        self.bar.set_message(note.to_string());
    }

    fn warn(&mut self, message: &str) {
        self.bar.println(format!("warning: {}: {message}", self.id));
    }
}

impl mwm_pipe::pipeline::exec::Observer for RunDisplay {
    fn started(&self, id: &str) -> Box<dyn Progress + Send> {
        match &self.multi {
            Some(m) => {
                let bar = m.insert_before(
                    self.overall.as_ref().unwrap_or(&ProgressBar::hidden()),
                    ProgressBar::new(0),
                );
                bar.set_style(
                    ProgressStyle::with_template(
                        "{prefix} [{bar:25}] {human_pos}/{human_len} {per_sec:0} ETA {eta} {msg}",
                    )
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                bar.set_prefix(id.to_string());
                Box::new(InstanceBar {
                    id: id.to_string(),
                    bar,
                })
            }
            None => {
                self.line(format!("start  {id}"));
                Box::new(CliProgress::new(id, self.quiet))
            }
        }
    }

    fn finished(&self, id: &str, outcome: &mwm_pipe::pipeline::exec::Outcome) {
        use mwm_pipe::pipeline::exec::Outcome;
        let progress = self
            .study
            .lock()
            .map(|mut s| s.finish(id))
            .unwrap_or_default();
        if let Some(o) = &self.overall {
            o.inc(1);
            o.set_message(progress.clone());
        }
        match outcome {
            Outcome::Ran { seconds } => {
                self.line(format!("ran    {id} in {seconds:.1} s {progress}"))
            }
            Outcome::Cached => {}
            Outcome::Failed { message, log } => self.line(format!(
                "FAILED {id}: {message} ({})",
                mwm_pipe::pipeline::exec::log_text(log)
            )),
            Outcome::Skipped { because } => self.line(format!("skip   {id}: {because}")),
        }
    }

    fn note(&self, message: &str) {
        self.line(message.to_string());
    }

    fn notice(&self, message: &str) {
        // Shown even with --quiet.
        match &self.multi {
            Some(m) => {
                let _ = m.println(message);
            }
            None => eprintln!("{message}"),
        }
    }

    fn warning(&self, id: &str, message: &str) {
        // Shown even with --quiet.
        match &self.multi {
            Some(m) => {
                let _ = m.println(format!("warning: {id}: {message}"));
            }
            None => eprintln!("warning: {id}: {message}"),
        }
    }
}
