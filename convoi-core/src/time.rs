//! Time as integer nanoseconds: the stamps of messages, carried unchanged
//! from the message header through the pipeline to the recording, so that a
//! replay sees exactly the stamps the robot saw. Seconds (f64) only for
//! arithmetic at the edges.

use serde::{Deserialize, Serialize};

/// A point in time: nanoseconds since the epoch of the clock the stamps are
/// in (ROS time — the system clock — on the robot; sim time in the simulator).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Stamp(pub i64);

impl Stamp {
    /// The epoch.
    pub const ZERO: Stamp = Stamp(0);

    /// From seconds (rounded to the nearest nanosecond; saturates, NaN → 0).
    pub fn from_secs_f64(s: f64) -> Self {
        Stamp((s * 1e9).round() as i64)
    }

    /// As seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// `self − earlier` in seconds (negative when `earlier` is later).
    pub fn seconds_since(self, earlier: Stamp) -> f64 {
        (self.0 as i128 - earlier.0 as i128) as f64 * 1e-9
    }

    /// Whether a measurement stamped `self` is usable at `now`: not older
    /// than `max_age` seconds, and not from the future (a stamp ahead of the
    /// clock is a broken clock or a broken driver, not a fresh reading).
    pub fn is_fresh_at(self, now: Stamp, max_age: f64) -> bool {
        let age = now.seconds_since(self);
        age >= 0.0 && age <= max_age
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_trip_and_freshness() {
        let s = Stamp::from_secs_f64(1.5);
        assert_eq!(s, Stamp(1_500_000_000));
        assert_eq!(s.as_secs_f64(), 1.5);
        assert!(s.is_fresh_at(Stamp(1_900_000_000), 0.5));
        assert!(s.is_fresh_at(s, 0.5));
        assert!(!s.is_fresh_at(Stamp(2_000_000_001), 0.5), "too old");
        assert!(!s.is_fresh_at(Stamp(1_499_999_999), 0.5), "from the future");
        // 584 years apart: no overflow, and too old for any sensible limit.
        assert!(Stamp(i64::MIN).is_fresh_at(Stamp(i64::MAX), 1e300));
        assert!(!Stamp(i64::MIN).is_fresh_at(Stamp(i64::MAX), 1e9));
        assert_eq!(Stamp::from_secs_f64(f64::NAN), Stamp(0));
    }
}
