//! Bad input is logged once per kind, not once per message: a lidar in the
//! wrong frame at 40 Hz must not flood the journal.

use crate::pipeline::ingest::{IngestError, IngestErrorKind};
use std::collections::HashSet;

/// Most characters of one logged message: the strings from outside in it
/// are already cut ([`convoi_core::quoted`]); this bounds the line whatever
/// was missed.
const MAX_LINE_CHARS: usize = 1000;

/// Remembers which kinds of refusal were logged ([`IngestErrorKind`]: a
/// scan in a wrong frame, one with a zero increment, …; a finite set).
#[derive(Debug, Default)]
pub struct LogOnce {
    seen: HashSet<IngestErrorKind>,
    suppressed: u64,
}

impl LogOnce {
    /// Logs `error` for `input` at warn level the first time its kind is seen.
    pub fn warn(&mut self, input: &str, error: &IngestError) {
        if !self.seen.insert(error.kind) {
            self.suppressed += 1;
            return;
        }
        let message = convoi_core::quoted::cut_to(&error.message, MAX_LINE_CHARS);
        tracing::warn!(
            input,
            "dropped: {message} (logged once; later ones are counted in the status)"
        );
    }

    /// Messages dropped without a log line.
    pub fn suppressed(&self) -> u64 {
        self.suppressed
    }
}

/// Lets one log line through per interval, from any thread: for events that
/// are normal one at a time but can come in floods (a new goal, a frame that
/// does not decode). Lines held back are counted.
#[derive(Debug)]
pub struct RateLimit {
    interval_ns: u64,
    next_ns: std::sync::atomic::AtomicU64,
    held_back: std::sync::atomic::AtomicU64,
}

impl RateLimit {
    /// At most one line per `interval`.
    pub fn new(interval: std::time::Duration) -> Self {
        Self {
            interval_ns: interval.as_nanos() as u64,
            next_ns: std::sync::atomic::AtomicU64::new(0),
            held_back: std::sync::atomic::AtomicU64::new(0),
        }
    }

    /// Whether a line may be logged now; `Some(n)` with the lines held back
    /// since the last one.
    pub fn ready(&self) -> Option<u64> {
        use std::sync::atomic::Ordering;
        static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
        let now = START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_nanos() as u64;
        let next = self.next_ns.load(Ordering::Relaxed);
        if now >= next
            && self
                .next_ns
                .compare_exchange(
                    next,
                    now + self.interval_ns,
                    Ordering::Relaxed,
                    Ordering::Relaxed,
                )
                .is_ok()
        {
            Some(self.held_back.swap(0, Ordering::Relaxed))
        } else {
            self.held_back.fetch_add(1, Ordering::Relaxed);
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_gets_one_line_per_interval_and_the_rest_counted() {
        let limit = RateLimit::new(std::time::Duration::from_secs(3600));
        assert_eq!(limit.ready(), Some(0));
        for _ in 0..1_000_000 {
            assert_eq!(limit.ready(), None);
        }
        let fast = RateLimit::new(std::time::Duration::ZERO);
        assert_eq!(fast.ready(), Some(0));
        assert_eq!(fast.ready(), Some(0));
        let mut once = LogOnce::default();
        for i in 0..100 {
            // The same kind in other words (another wrong frame) is not logged again.
            let frame = IngestError::new(IngestErrorKind::Frame, format!("frame laser_{i}"));
            once.warn("scan", &frame);
        }
        assert_eq!(once.suppressed(), 99);
        once.warn("scan", &IngestError::new(IngestErrorKind::Stamp, "nanosec"));
        assert_eq!(once.suppressed(), 99, "another kind is logged");
    }

    #[test]
    fn what_is_remembered_is_bounded_in_bytes() {
        // Before, every distinct text was remembered (32 of them, each up
        // to 1000 characters); now only the kinds are: 600 refusals with
        // 200 KB texts, of two kinds, keep two entries.
        let mut once = LogOnce::default();
        for i in 0..600 {
            let kind = if i % 2 == 0 {
                IngestErrorKind::Frame
            } else {
                IngestErrorKind::Scan("angle_min")
            };
            once.warn(
                "scan",
                &IngestError::new(kind, format!("{i} {}", "f".repeat(200_000))),
            );
        }
        assert_eq!(once.suppressed(), 598);
        assert_eq!(once.seen.len(), 2);
    }
}
