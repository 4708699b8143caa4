//! Whether the robot is at its goal: within the position tolerance, and
//! then turned to the goal's heading (when it has one) within the yaw
//! tolerance — Nav2's SimpleGoalChecker, stateful: once the position has
//! been reached, only the heading is checked, so turning in place on the
//! spot does not lose the goal to a centimetre of odometry drift.

use crate::frames::{Pose2, wrap_angle};

/// Where the robot stands with respect to its goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GoalCheck {
    /// Not within the position tolerance (or never was, for this goal).
    Far,
    /// At the position; the heading is `yaw_error` radians off (goal − robot):
    /// turn in place.
    Turn {
        /// Goal heading − robot heading, wrapped to (−π, π].
        yaw_error: f64,
    },
    /// At the position and heading: done.
    Reached,
}

/// The goal checker of one goal at a time.
#[derive(Debug, Clone)]
pub struct GoalChecker {
    xy_tolerance: f64,
    yaw_tolerance: f64,
    /// The goal whose position has been reached (stateful checking).
    reached_xy: Option<u64>,
}

impl GoalChecker {
    /// A checker with a position tolerance (metres) and a heading tolerance (radians).
    pub fn new(xy_tolerance: f64, yaw_tolerance: f64) -> Self {
        Self {
            xy_tolerance,
            yaw_tolerance,
            reached_xy: None,
        }
    }

    /// Checks the robot at `pose` against goal `id` at `(x, y)` with heading
    /// `yaw` (`None`: any heading). All in the same frame.
    pub fn check(&mut self, id: u64, pose: Pose2, goal: (f64, f64), yaw: Option<f64>) -> GoalCheck {
        if self.reached_xy != Some(id) {
            let d = (goal.0 - pose.x).hypot(goal.1 - pose.y);
            if d.is_nan() || d > self.xy_tolerance {
                return GoalCheck::Far;
            }
            self.reached_xy = Some(id);
        }
        match yaw {
            None => GoalCheck::Reached,
            Some(yaw) => {
                let yaw_error = wrap_angle(yaw - pose.yaw);
                if yaw_error.abs() <= self.yaw_tolerance {
                    GoalCheck::Reached
                } else {
                    GoalCheck::Turn { yaw_error }
                }
            }
        }
    }
}

/// The turn rate that closes `yaw_error` (radians) fastest without
/// overshooting: as fast as `w_max` allows, slowing so that deceleration
/// at `a_w` stops the turn at the heading (ω = √(2·a·|e|)), and
/// proportional within the last control period's worth of angle.
pub fn rotate_in_place(yaw_error: f64, w_max: f64, a_w: f64, period: f64) -> f64 {
    if !yaw_error.is_finite() {
        return 0.0;
    }
    let e = yaw_error.abs();
    let w = w_max.min((2.0 * a_w * e).sqrt()).min(e / period.max(1e-3));
    w.copysign(yaw_error)
}
