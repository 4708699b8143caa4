//! Odometry as the pipeline uses it, and a short history of it, so that the
//! pose at a camera image's capture is the pose at the image's stamp rather
//! than the newest one (the image may be 100 ms old when it arrives, and the
//! robot has moved on); and the rule that tells odometry that jumps from
//! odometry the robot could have driven ([`JumpGuard`]).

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

/// Metres odometry may move between two samples beyond what the robot can
/// drive in the time between their stamps (`max_linear_velocity × Δt`)
/// before it counts as a jump: wheel slip, an EKF's correction and a stamp's
/// jitter stay far below it, a second publisher or a driver restart far above.
pub const JUMP_SLACK: f64 = 0.5;

/// Seconds (of odometry stamps) the odometry must be consistent after a jump
/// before it is trusted again.
pub const JUMP_SETTLE: f64 = 1.0;

/// An odometry jump: the pose moved `moved` metres in `elapsed` seconds of
/// stamps, where at most `allowed` were possible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// Distance between the two poses, metres.
    pub moved: f64,
    /// Time between their stamps, seconds (its magnitude: a stamp may go back).
    pub elapsed: f64,
    /// What the robot could have driven in that time plus [`JUMP_SLACK`], metres.
    pub allowed: f64,
}

impl std::fmt::Display for Jump {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "odometry jumped {:.2} m in {:.3} s, farther than the {:.2} m the robot can drive; \
             stopped until it is consistent for {JUMP_SETTLE} s",
            self.moved, self.elapsed, self.allowed
        )
    }
}

/// Watches consecutive odometry samples for jumps: a sample farther from the
/// one before than `max_speed × Δt +` [`JUMP_SLACK`] is a jump, and the
/// odometry stays untrusted until it has been consistent (every sample
/// within the rule of the one before) for [`JUMP_SETTLE`] seconds of stamps
/// after the last jump. A driver restart that resets odometry to the origin
/// is one jump and is trusted again a second later; a second publisher whose
/// poses alternate with the first's jumps on every other sample and never
/// settles. Fixed size: feeding it never allocates.
#[derive(Debug, Clone)]
pub struct JumpGuard {
    max_speed: f64,
    last: Option<(Stamp, Pose2)>,
    /// The last jump and the stamp of the sample it jumped to, while unsettled.
    jump: Option<(Jump, Stamp)>,
}

impl JumpGuard {
    /// A guard for a robot that drives at most `max_speed` m/s.
    pub fn new(max_speed: f64) -> Self {
        Self {
            max_speed: max_speed.abs(),
            last: None,
            jump: None,
        }
    }

    /// Feeds a sample (the same sample again changes nothing); returns the
    /// jump the odometry has not yet settled from, if any. A pose that is
    /// not finite is ignored.
    pub fn observe(&mut self, stamp: Stamp, pose: Pose2) -> Option<Jump> {
        if !pose.is_finite() || self.last == Some((stamp, pose)) {
            return self.unsettled();
        }
        if let Some((t0, p0)) = self.last {
            let elapsed = (stamp.0.saturating_sub(t0.0) as f64 * 1e-9).abs();
            let moved = (pose.x - p0.x).hypot(pose.y - p0.y);
            let allowed = self.max_speed * elapsed + JUMP_SLACK;
            if moved > allowed {
                self.jump = Some((
                    Jump {
                        moved,
                        elapsed,
                        allowed,
                    },
                    stamp,
                ));
            } else if let Some((_, since)) = self.jump
                && stamp.0.saturating_sub(since.0) as f64 * 1e-9 >= JUMP_SETTLE
            {
                self.jump = None;
            }
        }
        self.last = Some((stamp, pose));
        self.unsettled()
    }

    /// The jump the odometry has not yet settled from, if any.
    pub fn unsettled(&self) -> Option<Jump> {
        self.jump.map(|(j, _)| j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jump_stays_until_the_odometry_is_consistent_for_the_settle_time() {
        let ms = |t: i64| Stamp(t * 1_000_000);
        let mut g = JumpGuard::new(0.3);
        // Driving at 0.3 m/s, a sample every 20 ms: consistent.
        for k in 0..50 {
            assert_eq!(
                g.observe(ms(20 * k), Pose2::new(0.006 * k as f64, 0.0, 0.0)),
                None
            );
        }
        // 1 m sideways in 20 ms: a jump (0.3 × 0.02 + 0.5 = 0.506 m possible).
        let j = g
            .observe(ms(1000), Pose2::new(0.3, 1.0, 0.0))
            .expect("a jump");
        assert!(
            (j.moved - 1.0).abs() < 0.01 && (j.allowed - 0.506).abs() < 1e-9,
            "{j:?}"
        );
        assert!(
            j.to_string()
                .starts_with("odometry jumped 1.00 m in 0.020 s"),
            "{j}"
        );
        // The same sample again: still the jump, nothing new.
        assert_eq!(g.observe(ms(1000), Pose2::new(0.3, 1.0, 0.0)), Some(j));
        // Consistent from the new pose on: untrusted for 1 s of stamps, then trusted.
        for k in 1..50 {
            assert_eq!(
                g.observe(ms(1000 + 20 * k), Pose2::new(0.3, 1.0, 0.0)),
                Some(j),
                "{k}"
            );
        }
        assert_eq!(g.observe(ms(2000), Pose2::new(0.3, 1.0, 0.0)), None);
        // A driver restart: back to the origin, then settled a second later.
        assert!(g.observe(ms(2020), Pose2::default()).is_some());
        assert!(g.observe(ms(2500), Pose2::default()).is_some());
        assert_eq!(g.observe(ms(3020), Pose2::default()), None);
        // A second publisher 5 m away, alternating at 50 Hz: never settles.
        for k in 0..200 {
            let x = if k % 2 == 0 { 5.0 } else { 0.0 };
            assert!(
                g.observe(ms(4000 + 20 * k), Pose2::new(x, 0.0, 0.0))
                    .is_some(),
                "{k}"
            );
        }
        // A stamp that goes back counts its magnitude; a NaN pose is ignored.
        let mut g = JumpGuard::new(0.3);
        g.observe(ms(1000), Pose2::default());
        assert_eq!(g.observe(ms(900), Pose2::new(0.01, 0.0, 0.0)), None);
        assert_eq!(g.observe(ms(920), Pose2::new(f64::NAN, 0.0, 0.0)), None);
        assert!(g.observe(ms(900), Pose2::new(0.6, 0.0, 0.0)).is_some());
    }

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
