//! Odometry as the pipeline uses it, and a short history of it, so that the
//! pose at a camera image's capture is the pose at the image's stamp rather
//! than the newest one (the image may be 100 ms old when it arrives, and the
//! robot has moved on).

use crate::frames::{Pose2, wrap_angle};
use crate::time::Stamp;
use std::collections::VecDeque;

/// `nav_msgs/Odometry` as the pipeline uses it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// Pose in the odom frame.
    pub pose: Pose2,
    /// Forward velocity, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
}

/// The last `capacity` odometry poses with their stamps, oldest first.
#[derive(Debug, Clone)]
pub struct OdometryHistory {
    entries: VecDeque<(Stamp, Pose2)>,
    capacity: usize,
}

/// Why no pose is known at a stamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HistoryGap {
    /// No odometry has been recorded.
    Empty,
    /// The stamp is older than the history (by this many nanoseconds).
    TooOld(i64),
    /// The stamp is newer than the newest odometry by more than the tolerance.
    TooNew(i64),
}

impl OdometryHistory {
    /// A history of at most `capacity` poses (at least 2).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(2);
        Self {
            entries: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Records a pose. Out-of-order stamps (older than the newest) are
    /// dropped: a history must be monotonic to be interpolated.
    pub fn push(&mut self, stamp: Stamp, pose: Pose2) {
        if self.entries.back().is_some_and(|&(s, _)| stamp <= s) || !pose.is_finite() {
            return;
        }
        if self.entries.len() == self.capacity {
            self.entries.pop_front();
        }
        self.entries.push_back((stamp, pose));
    }

    /// Number of poses held.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no pose is held.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The pose at `stamp`: interpolated between the two poses around it
    /// (yaw along the shorter way), or the newest pose when `stamp` is at
    /// most `tolerance_ns` newer than it. Never extrapolated further.
    pub fn pose_at(&self, stamp: Stamp, tolerance_ns: i64) -> Result<Pose2, HistoryGap> {
        let (&(first_t, first), &(last_t, last)) = match (self.entries.front(), self.entries.back())
        {
            (Some(f), Some(l)) => (f, l),
            _ => return Err(HistoryGap::Empty),
        };
        if stamp >= last_t {
            let ahead = stamp.0.saturating_sub(last_t.0);
            return if ahead <= tolerance_ns {
                Ok(last)
            } else {
                Err(HistoryGap::TooNew(ahead))
            };
        }
        if stamp < first_t {
            return Err(HistoryGap::TooOld(first_t.0.saturating_sub(stamp.0)));
        }
        if stamp == first_t {
            return Ok(first);
        }
        // The first entry newer than `stamp`; the one before it is at or older.
        let i = self.entries.partition_point(|&(s, _)| s <= stamp);
        let (t0, a) = self.entries[i - 1];
        let (t1, b) = self.entries[i];
        let f = (stamp.0 - t0.0) as f64 / (t1.0 - t0.0) as f64;
        Ok(Pose2::new(
            a.x + f * (b.x - a.x),
            a.y + f * (b.y - a.y),
            wrap_angle(a.yaw + f * wrap_angle(b.yaw - a.yaw)),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_poses_and_refuses_outside() {
        let mut h = OdometryHistory::new(3);
        assert_eq!(h.pose_at(Stamp(0), 0), Err(HistoryGap::Empty));
        h.push(Stamp(0), Pose2::new(0.0, 0.0, 3.0));
        h.push(Stamp(100), Pose2::new(1.0, 2.0, -3.0));
        let p = h.pose_at(Stamp(25), 0).unwrap();
        assert!((p.x - 0.25).abs() < 1e-12 && (p.y - 0.5).abs() < 1e-12);
        // 3.0 → −3.0 turns the short way through π.
        let mid = h.pose_at(Stamp(50), 0).unwrap();
        assert!(
            (mid.yaw.abs() - std::f64::consts::PI).abs() < 1e-9,
            "{mid:?}"
        );
        assert_eq!(
            h.pose_at(Stamp(110), 10).unwrap(),
            Pose2::new(1.0, 2.0, -3.0)
        );
        assert_eq!(h.pose_at(Stamp(111), 10), Err(HistoryGap::TooNew(11)));
        // Out of order: ignored.
        h.push(Stamp(50), Pose2::default());
        assert_eq!(h.len(), 2);
        h.push(Stamp(200), Pose2::new(2.0, 0.0, 0.0));
        h.push(Stamp(300), Pose2::new(3.0, 0.0, 0.0));
        // Capacity 3: stamp 0 is gone.
        assert_eq!(h.pose_at(Stamp(0), 0), Err(HistoryGap::TooOld(100)));
        assert_eq!(h.pose_at(Stamp(250), 0).unwrap().x, 2.5);
    }
}
