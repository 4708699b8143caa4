//! The recording's health as the daemon's status shows it, and the
//! recorder's back-off after a failed write (a full disk): the file is
//! given up as the failure left it, messages are counted and not written,
//! and a new file of the series is tried after 1 s, then after twice as
//! long each time it fails again, at most [`MAX_RETRY`] apart.

use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The wait before the first new file after a failed write.
pub const FIRST_RETRY: Duration = Duration::from_secs(1);
/// The longest wait between two tries.
pub const MAX_RETRY: Duration = Duration::from_secs(30);

/// What the recorder is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordingState {
    /// Writing.
    Recording,
    /// A write failed: a new file is tried after a wait; meanwhile
    /// messages are not written (counted as failed).
    Retrying,
    /// A write to the one file failed (no series to start a new file of):
    /// nothing more is written.
    Failed,
    /// No file (only the live view's tap), or the recorder has not started.
    #[default]
    Off,
}

/// The recorder's health, as the recorder thread last set it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Health {
    pub state: RecordingState,
    pub file: Option<PathBuf>,
    pub error: Option<String>,
    pub retry_at: Option<Instant>,
}

/// The recording in the daemon's status.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordingStatus {
    /// What the recorder is doing.
    pub state: RecordingState,
    /// The file being written (while retrying: the last one).
    pub file: Option<PathBuf>,
    /// Why the last write failed, while it is not resolved.
    pub error: Option<String>,
    /// New files tried after failed writes.
    pub retries: u64,
    /// Seconds to the next try, while retrying.
    pub retry_in_s: Option<f64>,
    /// Messages written.
    pub written: u64,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Messages not written: a write failed, or the recorder waits to retry.
    pub failed: u64,
    /// Files started.
    pub files: u64,
}

/// When to try a new file.
#[derive(Debug)]
pub(crate) struct Backoff {
    delay: Duration,
    at: Option<Instant>,
}

impl Backoff {
    pub(crate) fn new() -> Self {
        Self {
            delay: FIRST_RETRY,
            at: None,
        }
    }

    /// Whether a write failed and no new file has been started since.
    pub(crate) fn waiting(&self) -> bool {
        self.at.is_some()
    }

    /// Whether the time to try again has come.
    pub(crate) fn due(&self, now: Instant) -> bool {
        self.at.is_some_and(|t| now >= t)
    }

    /// A write (or a try) failed at `now`: the next try is after the
    /// current delay, which then doubles up to [`MAX_RETRY`]. Returns the
    /// time of the next try.
    pub(crate) fn failed(&mut self, now: Instant) -> Instant {
        let at = now + self.delay;
        self.at = Some(at);
        self.delay = (self.delay * 2).min(MAX_RETRY);
        at
    }

    /// A new file was started: the next failure waits [`FIRST_RETRY`] again.
    pub(crate) fn recovered(&mut self) {
        *self = Self::new();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wait_doubles_from_1_s_to_at_most_30_s_and_resets() {
        let mut b = Backoff::new();
        let t = Instant::now();
        assert!(!b.waiting() && !b.due(t));
        let waits: Vec<u64> = (0..7).map(|_| (b.failed(t) - t).as_secs()).collect();
        assert_eq!(waits, [1, 2, 4, 8, 16, 30, 30]);
        assert!(b.waiting() && !b.due(t) && b.due(t + MAX_RETRY));
        b.recovered();
        assert!(!b.waiting());
        assert_eq!((b.failed(t) - t).as_secs(), 1);
    }
}
