//! `builtin_interfaces`: time and durations as the ROS IDL writes them.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: `int32 sec`, `uint32 nanosec`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the clock's epoch (may be negative).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Time {
    /// Integer nanoseconds since the epoch (`None` when `nanosec` is not below 10⁹).
    pub fn to_nanos(self) -> Option<i64> {
        (self.nanosec < 1_000_000_000)
            .then(|| i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec))
    }

    /// From integer nanoseconds since the epoch; `None` outside the range of `int32 sec`.
    pub fn from_nanos(ns: i64) -> Option<Self> {
        let sec = i32::try_from(ns.div_euclid(1_000_000_000)).ok()?;
        Some(Self {
            sec,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        })
    }
}

/// `builtin_interfaces/msg/Duration`: `int32 sec`, `uint32 nanosec` (the
/// span is `sec + nanosec / 10⁹`, `nanosec` in `0..1_000_000_000`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds (negative for a negative span).
    pub sec: i32,
    /// Nanoseconds added to `sec`, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Duration {
    /// From integer nanoseconds; `None` outside the range of `int32 sec`.
    pub fn from_nanos(ns: i64) -> Option<Self> {
        let sec = i32::try_from(ns.div_euclid(1_000_000_000)).ok()?;
        Some(Self {
            sec,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        })
    }
}
