//! Collects every problem of a config instead of stopping at the first.

use std::fmt;

/// One thing wrong with a config file: the key and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Dotted key path, e.g. `planner.dt`.
    pub key: String,
    /// What is wrong, naming the value and what is allowed.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

/// `v` as people write it: `1e-300`, not three hundred zeros.
pub(crate) fn number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && (v.abs() < 1e-4 || v.abs() >= 1e9) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// An end of an allowed interval.
#[derive(Debug, Clone, Copy)]
pub(crate) enum End {
    /// The bound itself is allowed.
    Incl(f64),
    /// The bound itself is not allowed.
    Excl(f64),
}

/// Accumulates problems.
#[derive(Debug, Default)]
pub(crate) struct Checker {
    pub(crate) problems: Vec<Problem>,
}

impl Checker {
    pub(crate) fn problem(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem {
            key: key.into(),
            message: message.into(),
        });
    }

    /// `value` must be finite and inside the interval `lo, hi`.
    pub(crate) fn range(&mut self, key: &str, value: f64, lo: End, hi: End) {
        let ok_lo = match lo {
            End::Incl(b) => value >= b,
            End::Excl(b) => value > b,
        };
        let ok_hi = match hi {
            End::Incl(b) => value <= b,
            End::Excl(b) => value < b,
        };
        if !(value.is_finite() && ok_lo && ok_hi) {
            let (l, lb) = match lo {
                End::Incl(b) => ('[', b),
                End::Excl(b) => ('(', b),
            };
            let (h, hb) = match hi {
                End::Incl(b) => (']', b),
                End::Excl(b) => (')', b),
            };
            self.problem(
                key,
                format!(
                    "{} is out of range: allowed {l}{}, {}{h}",
                    number(value),
                    number(lb),
                    number(hb)
                ),
            );
        }
    }

    /// An integer `value` must lie in `lo..=hi`.
    pub(crate) fn count(&mut self, key: &str, value: usize, lo: usize, hi: usize) {
        if value < lo || value > hi {
            self.problem(
                key,
                format!("{value} is out of range: allowed {lo} to {hi}"),
            );
        }
    }

    /// A string must not be blank.
    pub(crate) fn non_empty(&mut self, key: &str, value: &str) {
        if value.trim().is_empty() {
            self.problem(key, "must not be empty");
        }
    }
}
