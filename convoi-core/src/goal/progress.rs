//! Whether the robot is still getting somewhere: it must move
//! `radius` metres from where it last made progress within `time_s`
//! seconds (Nav2's SimpleProgressChecker: 0.5 m in 10 s), else the goal
//! fails with FAILED_TO_MAKE_PROGRESS.

use crate::frames::Pose2;
use crate::time::Stamp;

/// The progress checker of one goal.
#[derive(Debug, Clone)]
pub struct ProgressChecker {
    radius: f64,
    time_s: f64,
    /// Where and when progress was last made.
    baseline: Option<(Pose2, Stamp)>,
}

impl ProgressChecker {
    /// A checker that wants `radius` metres within `time_s` seconds.
    pub fn new(radius: f64, time_s: f64) -> Self {
        Self {
            radius,
            time_s,
            baseline: None,
        }
    }

    /// Starts over (a new goal, or a turn in place at the goal, which is
    /// progress of another kind).
    pub fn reset(&mut self) {
        self.baseline = None;
    }

    /// The robot at `pose` at `now`: `Err(seconds)` when it has not moved
    /// `radius` in the last `time_s` (the seconds since it last did).
    pub fn check(&mut self, pose: Pose2, now: Stamp) -> Result<(), f64> {
        let Some((at, since)) = self.baseline else {
            self.baseline = Some((pose, now));
            return Ok(());
        };
        if (pose.x - at.x).hypot(pose.y - at.y) >= self.radius {
            self.baseline = Some((pose, now));
            return Ok(());
        }
        let waited = now.seconds_since(since);
        if waited > self.time_s {
            Err(waited)
        } else {
            Ok(())
        }
    }
}
