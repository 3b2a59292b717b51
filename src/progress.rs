//! How long-running library code reports progress. The library never prints; the CLI implements this
//! with progress bars on a terminal and periodic log lines elsewhere.

/// Receives progress of one unit of work (a training run, a stage instance).
pub trait Progress {
    /// `done` of `total` units (env steps for training) are complete; `note` is a short status.
    fn advance(&mut self, done: u64, total: u64, note: &str);
    /// Something the user should know that did not stop the work (e.g. a snapshot that could not be
    /// used, so training started over).
    fn warn(&mut self, _message: &str) {}
}

/// Ignores progress (tests, nested work).
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {
    fn advance(&mut self, _done: u64, _total: u64, _note: &str) {}
}
