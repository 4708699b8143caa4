//! Bad input is logged once per kind, not once per message: a lidar in the
//! wrong frame at 40 Hz must not flood the journal.

use std::collections::HashSet;

/// How many distinct messages one input remembers before it goes quiet.
const REMEMBERED: usize = 32;

/// Remembers which messages were logged.
#[derive(Debug, Default)]
pub struct LogOnce {
    seen: HashSet<String>,
    suppressed: u64,
}

impl LogOnce {
    /// Logs `message` for `input` at warn level the first time it is seen.
    pub fn warn(&mut self, input: &str, message: &str) {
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
