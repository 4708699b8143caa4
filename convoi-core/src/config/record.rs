//! `[record]`: MCAP recording of `convoi run` — every input as received,
//! every output and every decision (docs/record.md).

use serde::{Deserialize, Serialize};

use super::validate::{Checker, End::*};

/// `[record]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RecordSection {
    /// Directory the recordings go to (`convoi-<unix seconds>.mcap`); empty:
    /// no recording (`convoi run --record DIR` turns it on).
    pub directory: String,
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
}
