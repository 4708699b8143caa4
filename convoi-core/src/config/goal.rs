//! `[goal]`: when a goal counts as reached, when it fails, and how goals in
//! other frames are brought into odom — the robot's goal semantics, as
//! Nav2's goal checker, progress checker and controller server have them.

use serde::{Deserialize, Serialize};

use super::validate::{Checker, End::*};

/// `[goal]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GoalSection {
    /// Heading error at the goal that still counts as reached, degrees
    /// (Nav2's `yaw_goal_tolerance`, 0.25 rad). The position's tolerance is
    /// `planner.goal_tolerance`.
    pub yaw_tolerance_deg: f64,
    /// Ignore the goal's orientation: reached at the position, whatever the
    /// heading. For goal sources that send no meaningful orientation (an
    /// identity quaternion is a heading of 0, east in odom or map, and is
    /// honoured unless this is set).
    pub ignore_yaw: bool,
    /// The robot must move this far (metres) ...
    pub progress_radius: f64,
    /// ... within this many seconds, or the goal fails with
    /// FAILED_TO_MAKE_PROGRESS (Nav2's SimpleProgressChecker: 0.5 m in 10 s).
    pub progress_time_s: f64,
    /// Seconds without an admissible sample (the planner found no safe
    /// motion) after which the goal fails with NO_VALID_CONTROL.
    pub no_valid_control_s: f64,
    /// A transform on the way from the goal's frame to odom older than this
    /// (seconds) rejects or aborts the goal, naming both frames.
    pub transform_tolerance_s: f64,
    /// A `follow_path` goal with a VLM: the VLM's answered path is followed
    /// while every point of it lies within this many metres of the route,
    /// else the route is.
    pub route_corridor: f64,
}

impl Default for GoalSection {
    fn default() -> Self {
        Self {
            yaw_tolerance_deg: 0.25_f64.to_degrees(),
            ignore_yaw: false,
            progress_radius: 0.5,
            progress_time_s: 10.0,
            no_valid_control_s: 5.0,
            transform_tolerance_s: 1.0,
            route_corridor: 1.5,
        }
    }
}

/// Checks `[goal]`.
pub(crate) fn check_goal(g: &GoalSection, k: &mut Checker) {
    k.range(
        "goal.yaw_tolerance_deg",
        g.yaw_tolerance_deg,
        Excl(0.0),
        Incl(180.0),
    );
    k.range(
        "goal.progress_radius",
        g.progress_radius,
        Excl(0.0),
        Incl(100.0),
    );
    k.range(
        "goal.progress_time_s",
        g.progress_time_s,
        Excl(0.0),
        Incl(3600.0),
    );
    k.range(
        "goal.no_valid_control_s",
        g.no_valid_control_s,
        Excl(0.0),
        Incl(3600.0),
    );
    k.range(
        "goal.route_corridor",
        g.route_corridor,
        Excl(0.0),
        Incl(100.0),
    );
    k.range(
        "goal.transform_tolerance_s",
        g.transform_tolerance_s,
        Excl(0.0),
        Incl(3600.0),
    );
}
