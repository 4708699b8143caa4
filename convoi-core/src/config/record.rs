//! `[record]`: MCAP recording of `convoi run` — every input as received,
//! every output and every decision (docs/record.md).

use serde::{Deserialize, Serialize};

use super::validate::{Checker, End::*, number};

/// The smallest `record.max_file_mb` other than 0: ten 1 MB chunks, a few
/// seconds of a compressed camera.
const MIN_FILE_MB: f64 = 10.0;

/// The smallest `record.max_file_minutes` other than 0: at most one new file
/// a minute (`0.00001` made 280 files in 5 s).
const MIN_FILE_MINUTES: f64 = 1.0;

/// `[record]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RecordSection {
    /// Directory the recordings go to (`convoi-<unix seconds>-<index>.mcap`);
    /// empty: no recording (`convoi run --record DIR` turns it on).
    pub directory: String,
    /// Start a new file when the current one holds this many megabytes
    /// (10⁶ bytes, before compression); 0: no limit, else at least 10.
    pub max_file_mb: f64,
    /// Start a new file when the current one is this many minutes old; 0: no
    /// limit, else at least 1.
    pub max_file_minutes: f64,
    /// Topics not recorded (absolute names, e.g. `/convoi/status`); the
    /// live view still shows them.
    pub exclude: Vec<String>,
    /// Record the camera images (the largest topic by far).
    pub images: bool,
    /// Messages waiting for the disk before new ones are dropped (and counted).
    pub queue: usize,
    /// A chunk is closed and written at least this often, seconds: what a
    /// killed process can lose.
    pub flush_interval_s: f64,
}

impl Default for RecordSection {
    fn default() -> Self {
        Self {
            directory: String::new(),
            max_file_mb: 0.0,
            max_file_minutes: 0.0,
            exclude: Vec::new(),
            images: true,
            queue: 4096,
            flush_interval_s: 1.0,
        }
    }
}

/// Checks `[record]`.
pub(crate) fn check_record(r: &RecordSection, k: &mut Checker) {
    k.count("record.queue", r.queue, 16, 1_000_000);
    k.range(
        "record.flush_interval_s",
        r.flush_interval_s,
        Excl(0.0),
        Incl(60.0),
    );
    k.range("record.max_file_mb", r.max_file_mb, Incl(0.0), Incl(1e6));
    k.range(
        "record.max_file_minutes",
        r.max_file_minutes,
        Incl(0.0),
        Incl(7.0 * 24.0 * 60.0),
    );
    if r.max_file_mb > 0.0 && r.max_file_mb < MIN_FILE_MB {
        k.problem(
            "record.max_file_mb",
            format!(
                "{} MB is too small: allowed 0 (no limit) or at least {MIN_FILE_MB}",
                number(r.max_file_mb)
            ),
        );
    }
    if r.max_file_minutes > 0.0 && r.max_file_minutes < MIN_FILE_MINUTES {
        k.problem(
            "record.max_file_minutes",
            format!(
                "{} minutes is too short: allowed 0 (no limit) or at least {MIN_FILE_MINUTES}",
                number(r.max_file_minutes)
            ),
        );
    }
    for (i, t) in r.exclude.iter().enumerate() {
        if !t.starts_with('/') || t.len() < 2 || t.contains(char::is_whitespace) {
            k.problem(
                format!("record.exclude[{i}]"),
                format!("{t:?} is not an absolute topic name (like \"/convoi/status\")"),
            );
        }
    }
}

impl RecordSection {
    /// The size limit of one file, bytes.
    pub fn max_file_bytes(&self) -> Option<u64> {
        (self.max_file_mb > 0.0).then_some((self.max_file_mb * 1e6) as u64)
    }

    /// The age limit of one file, seconds.
    pub fn max_file_seconds(&self) -> Option<f64> {
        (self.max_file_minutes > 0.0).then_some(self.max_file_minutes * 60.0)
    }
}
