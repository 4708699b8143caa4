//! The control step: newest scan → O_t, newest odometry and goal, the
//! reference path in the robot frame, one DWA step (Q2 while a reference point
//! lies ahead, Q1 otherwise), or zero velocity when an input is stale.

use super::slots::InputSlots;
use convoi_core::config::PlatformConfig;
use convoi_core::grid::{GridBuilder, LocalMap};
use convoi_core::planner::{Command, PlanInput, PlanOutcome, Planner};
use nalgebra::Point2;

/// Why the step commanded what it did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlStatus {
    /// The planner decided.
    Planned(PlanOutcome),
    /// No goal has been given: stand still.
    NoGoal,
    /// An input is missing or older than `planner.stale_after`: zero velocity.
    Stale(StaleInput),
    /// The newest scan has unusable header fields: zero velocity.
    BadScan,
}

/// Which input is stale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StaleInput {
    /// The laser scan.
    Scan,
    /// The odometry.
    Odometry,
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// The twist to send.
    pub command: Command,
    /// Why.
    pub status: ControlStatus,
}

impl ControlOutput {
    /// Whether the reference cost (Q2) was part of the decision.
    pub fn used_reference(&self) -> bool {
        matches!(
            self.status,
            ControlStatus::Planned(PlanOutcome::Drive {
                used_reference: true,
                ..
            })
        )
    }
}

/// The control loop's state: planner, grid and their buffers.
#[derive(Debug)]
pub struct ControlLoop {
    builder: GridBuilder,
    map: LocalMap,
    planner: Planner,
    stale_after: f64,
    last_scan_stamp: Option<f64>,
    scan_ok: bool,
    reference_robot: Vec<(f64, f64)>,
}

impl ControlLoop {
    /// A control loop for `platform`.
    pub fn new(platform: &PlatformConfig) -> Self {
        let builder = GridBuilder::new(platform.grid_options());
        let map = builder.new_map();
        Self {
            builder,
            map,
            planner: Planner::new(platform.planner_params()),
            stale_after: platform.planner.stale_after,
            last_scan_stamp: None,
            scan_ok: false,
            reference_robot: Vec::with_capacity(64),
        }
    }

    /// The grid of the newest scan.
    pub fn map(&self) -> &LocalMap {
        &self.map
    }

    /// The planner (for its last trajectory).
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// One step at time `now` (same clock as the stamps). Never blocks; after
    /// warm-up it allocates nothing.
    pub fn step(&mut self, now: f64, inputs: &InputSlots) -> ControlOutput {
        let stop = |status| ControlOutput {
            command: Command::default(),
            status,
        };
        let scan = inputs.scan.load();
        let Some(scan) = scan.as_deref() else {
            return stop(ControlStatus::Stale(StaleInput::Scan));
        };
        if !fresh(now, scan.stamp, self.stale_after) {
            return stop(ControlStatus::Stale(StaleInput::Scan));
        }
        let odom = inputs.odom.load();
        let Some(odom) = odom.as_deref() else {
            return stop(ControlStatus::Stale(StaleInput::Odometry));
        };
        if !fresh(now, odom.stamp, self.stale_after) || !odom.value.pose.is_finite() {
            return stop(ControlStatus::Stale(StaleInput::Odometry));
        }
        if self.last_scan_stamp != Some(scan.stamp) {
            self.last_scan_stamp = Some(scan.stamp);
            self.scan_ok = self.builder.build(&scan.value, &mut self.map).is_ok();
        }
        if !self.scan_ok {
            return stop(ControlStatus::BadScan);
        }
        let goal = inputs.goal.load();
        let Some(goal) = goal.as_deref() else {
            return stop(ControlStatus::NoGoal);
        };
        let pose = odom.value.pose;
        let g = pose.inverse_transform_point(Point2::new(goal.value.0, goal.value.1));
        let reference = inputs.reference.load();
        match reference.as_deref() {
            Some(path) => path.in_robot_frame(pose, &mut self.reference_robot),
            None => self.reference_robot.clear(),
        }
        let report = self.planner.plan(&PlanInput {
            map: &self.map,
            velocity: (odom.value.v, odom.value.w),
            goal: (g.x, g.y),
            reference: &self.reference_robot,
        });
        ControlOutput {
            command: report.outcome.command(),
            status: ControlStatus::Planned(report.outcome),
        }
    }
}

/// Whether a stamp is recent enough (false for NaN stamps or clocks).
fn fresh(now: f64, stamp: f64, stale_after: f64) -> bool {
    (now - stamp)
        .partial_cmp(&stale_after)
        .is_some_and(|o| o.is_le())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::slots::Odometry;
    use convoi_core::config::parse_platform;
    use convoi_core::frames::Pose2;
    use convoi_core::reference::ReferencePath;
    use convoi_core::synthetic::{LidarModel, corridor, scan};

    fn setup() -> (ControlLoop, InputSlots) {
        let platform = parse_platform("").expect("defaults are valid");
        let slots = InputSlots::default();
        slots.put_scan(
            0.0,
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
        );
        slots.put_odom(
            0.0,
            Odometry {
                pose: Pose2::default(),
                v: 0.2,
                w: 0.0,
            },
        );
        (ControlLoop::new(&platform), slots)
    }

    #[test]
    fn stale_or_missing_inputs_stop_the_robot() {
        let (mut c, slots) = setup();
        assert_eq!(
            c.step(0.1, &InputSlots::default()).status,
            ControlStatus::Stale(StaleInput::Scan)
        );
        // No goal yet: stand still.
        assert_eq!(c.step(0.1, &slots).status, ControlStatus::NoGoal);
        slots.put_goal(0.0, (8.0, 0.0));
        let out = c.step(0.1, &slots);
        assert!(out.command.v > 0.0, "{out:?}");
        // One second later nothing new arrived: stale scan, zero velocity.
        let out = c.step(1.1, &slots);
        assert_eq!(out.status, ControlStatus::Stale(StaleInput::Scan));
        assert_eq!(out.command, Command::default());
        slots.put_scan(
            1.1,
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
        );
        assert_eq!(
            c.step(1.1, &slots).status,
            ControlStatus::Stale(StaleInput::Odometry)
        );
    }

    #[test]
    fn reference_path_switches_to_q2_and_goal_reached_stops() {
        let (mut c, slots) = setup();
        slots.put_goal(0.0, (8.0, 0.0));
        assert!(!c.step(0.0, &slots).used_reference());
        slots.put_reference(Some(ReferencePath::from_robot_frame(
            &[(2.5, -0.8)],
            Pose2::default(),
            "corridor",
        )));
        assert!(c.step(0.0, &slots).used_reference());
        slots.put_goal(0.0, (0.1, 0.0));
        assert_eq!(
            c.step(0.0, &slots).status,
            ControlStatus::Planned(PlanOutcome::GoalReached)
        );
    }
}
