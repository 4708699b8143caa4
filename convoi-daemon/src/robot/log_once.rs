//! Bad input is logged once per kind, not once per message: a lidar in the
//! wrong frame at 40 Hz must not flood the journal.

use std::collections::HashSet;

/// How many distinct messages one input remembers before it goes quiet.
const REMEMBERED: usize = 32;

/// Most characters of one logged message: the strings from outside in it
/// are already cut ([`convoi_core::quoted`]); this bounds the line whatever
/// was missed, and what is remembered.
const MAX_LINE_CHARS: usize = 1000;

/// Remembers which messages were logged.
#[derive(Debug, Default)]
pub struct LogOnce {
    seen: HashSet<String>,
    suppressed: u64,
}

impl LogOnce {
    /// Logs `message` for `input` at warn level the first time it is seen.
    pub fn warn(&mut self, input: &str, message: &str) {
        let message = convoi_core::quoted::cut_to(message, MAX_LINE_CHARS);
        let message = message.as_ref();
        if self.seen.contains(message) {
            self.suppressed += 1;
            return;
        }
        if self.seen.len() >= REMEMBERED {
            self.suppressed += 1;
            return;
        }
        self.seen.insert(message.to_string());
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
        for _ in 0..100 {
            once.warn("scan", "frame laser_upside_down");
        }
        assert_eq!(once.suppressed(), 99);
    }

    #[test]
    fn what_is_remembered_is_bounded_in_bytes() {
        let mut once = LogOnce::default();
        for i in 0..600 {
            once.warn("scan", &format!("{i} {}", "f".repeat(200_000)));
        }
        assert_eq!(once.suppressed(), 600 - REMEMBERED as u64);
        let kept: usize = once.seen.iter().map(String::len).sum();
        assert!(kept <= REMEMBERED * (MAX_LINE_CHARS + 40), "{kept} bytes");
    }
}
