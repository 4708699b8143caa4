//! The control step: newest scan → O_t, newest odometry and goal, the
//! reference path in the robot frame, one DWA step (Q2 while a reference point
//! lies ahead, Q1 otherwise), or zero velocity when an input is stale.

use super::goals::within_corridor;
use super::slots::{Goal, InputSlots};
use convoi_core::config::PlatformConfig;
use convoi_core::goal::{GoalCheck, GoalChecker, rotate_in_place};
use convoi_core::grid::{GridBuilder, LocalMap};
use convoi_core::odometry::Jump;
use convoi_core::planner::{Command, PlanInput, PlanOutcome, PlanReport, Planner};
use convoi_core::scan::ScanError;
use convoi_core::time::Stamp;
use nalgebra::Point2;
use std::time::Instant;

/// Why the step commanded what it did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlStatus {
    /// The planner decided.
    Planned(PlanOutcome),
    /// At the goal's position, turning in place to its heading (`yaw_error`
    /// radians to go, goal − robot).
    TurningToGoal {
        /// Radians still to turn.
        yaw_error: f64,
    },
    /// No goal has been given: stand still.
    NoGoal,
    /// The goal is not a finite point (the input layer refuses such goals;
    /// this is the last line of defence): stand still.
    BadGoal,
    /// An input is missing or older than `planner.stale_after`: zero velocity.
    Stale(StaleInput),
    /// The newest scan is unusable (header fields, no ranges, or mostly
    /// invalid readings: no scan): zero velocity.
    BadScan(ScanError),
    /// The odometry jumped farther than the robot can drive and has not been
    /// consistent for [`convoi_core::odometry::JUMP_SETTLE`] since (every
    /// message is checked as it is put, [`InputSlots::put_odom`]): zero velocity.
    OdometryJump(Jump),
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
    /// The goal the step drove to (its [`Goal::id`]), if there was one.
    pub goal: Option<u64>,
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
    limits: Limits,
    last_scan_stamp: Option<Stamp>,
    last_scan_received: Option<Instant>,
    scan_problem: Option<ScanError>,
    reference_robot: Vec<(f64, f64)>,
    last_command: Command,
    goal_checker: GoalChecker,
    period: f64,
    a_w: f64,
    route_corridor: f64,
    /// The planner's input and report of the last step, if it planned.
    last_plan: Option<LastPlan>,
}

/// What [`ControlLoop::last_plan`] needs besides the map and the reference
/// path the loop keeps anyway.
#[derive(Debug, Clone, Copy)]
struct LastPlan {
    velocity: (f64, f64),
    goal: (f64, f64),
    report: PlanReport,
}

/// The platform's velocity and acceleration limits, applied to every
/// command the planner gives (a last line of defence: the dynamic window
/// already keeps to them).
#[derive(Debug, Clone, Copy)]
struct Limits {
    v: (f64, f64),
    w: f64,
    /// Largest change of v and of ω in one control period.
    dv: f64,
    dw: f64,
}

impl Limits {
    /// `command` within the limits, changing from `last` by at most one
    /// period's acceleration; a non-finite command becomes zero velocity.
    fn apply(&self, command: Command, last: Command) -> Command {
        if !(command.v.is_finite() && command.w.is_finite()) {
            return Command::default();
        }
        let v = command
            .v
            .clamp(last.v - self.dv, last.v + self.dv)
            .clamp(self.v.0, self.v.1);
        let w = command
            .w
            .clamp(last.w - self.dw, last.w + self.dw)
            .clamp(-self.w, self.w);
        Command { v, w }
    }
}

impl ControlLoop {
    /// A control loop for `platform`.
    pub fn new(platform: &PlatformConfig) -> Self {
        let builder = GridBuilder::new(platform.grid_options());
        let map = builder.new_map();
        let r = &platform.robot;
        let period = 1.0 / platform.planner.rate_hz;
        Self {
            builder,
            map,
            planner: Planner::new(platform.planner_params()),
            stale_after: platform.planner.stale_after,
            limits: Limits {
                v: (r.min_linear_velocity, r.max_linear_velocity),
                w: r.max_angular_velocity,
                dv: r.max_linear_acceleration * period,
                dw: r.max_angular_acceleration * period,
            },
            last_scan_stamp: None,
            last_scan_received: None,
            scan_problem: None,
            reference_robot: Vec::with_capacity(64),
            last_command: Command::default(),
            goal_checker: GoalChecker::new(
                platform.planner.goal_tolerance,
                platform.goal.yaw_tolerance_deg.to_radians(),
            ),
            period,
            a_w: r.max_angular_acceleration,
            route_corridor: platform.goal.route_corridor,
            last_plan: None,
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

    /// The planner's input and report if the last step ran the planner
    /// (for recording planning inputs: `convoi eval --record-plan-inputs`).
    pub fn last_plan(&self) -> Option<(PlanInput<'_>, PlanReport)> {
        self.last_plan.map(|p| {
            (
                PlanInput {
                    map: &self.map,
                    velocity: p.velocity,
                    goal: p.goal,
                    reference: &self.reference_robot,
                },
                p.report,
            )
        })
    }

    /// When the scan the last step planned on reached its slot.
    pub fn last_scan_received(&self) -> Option<Instant> {
        self.last_scan_received
    }

    /// One step at time `now` (same clock as the stamps). Never blocks; after
    /// warm-up it allocates nothing. The command is finite and within the
    /// platform's velocity and acceleration limits; a stop is immediate.
    pub fn step(&mut self, now: Stamp, inputs: &InputSlots) -> ControlOutput {
        let out = self.decide(now, inputs);
        let command = match out.status {
            ControlStatus::Planned(_) | ControlStatus::TurningToGoal { .. } => {
                let c = self.limits.apply(out.command, self.last_command);
                // A speed limit holds from this step on, deceleration or not.
                match inputs.speed_cap() {
                    Some(cap) => Command {
                        v: c.v.clamp(-cap, cap),
                        ..c
                    },
                    None => c,
                }
            }
            _ => Command::default(),
        };
        self.last_command = command;
        ControlOutput { command, ..out }
    }

    fn decide(&mut self, now: Stamp, inputs: &InputSlots) -> ControlOutput {
        self.last_plan = None;
        let goal_id = inputs.goal.load().as_deref().map(|g| g.value.id);
        let stop = |status| ControlOutput {
            command: Command::default(),
            status,
            goal: goal_id,
        };
        let scan = inputs.scan.load();
        let Some(scan) = scan.as_deref() else {
            return stop(ControlStatus::Stale(StaleInput::Scan));
        };
        if !scan.stamp.is_fresh_at(now, self.stale_after) {
            return stop(ControlStatus::Stale(StaleInput::Scan));
        }
        let odom = inputs.odom.load();
        let Some(odom) = odom.as_deref() else {
            return stop(ControlStatus::Stale(StaleInput::Odometry));
        };
        if !odom.stamp.is_fresh_at(now, self.stale_after) || !odom.value.pose.is_finite() {
            return stop(ControlStatus::Stale(StaleInput::Odometry));
        }
        // Every odometry message was checked against the one before as it was put.
        if let Some(jump) = inputs.odom_jump.load().as_deref() {
            return stop(ControlStatus::OdometryJump(*jump));
        }
        if self.last_scan_stamp != Some(scan.stamp) {
            self.last_scan_stamp = Some(scan.stamp);
            self.last_scan_received = Some(scan.received);
            self.scan_problem = self.builder.build(&scan.value, &mut self.map).err();
        }
        if let Some(problem) = self.scan_problem {
            return stop(ControlStatus::BadScan(problem));
        }
        let goal = inputs.goal.load();
        let Some(goal) = goal.as_deref() else {
            return stop(ControlStatus::NoGoal);
        };
        let Goal {
            position: (gx, gy),
            yaw,
            id,
        } = goal.value;
        if !(gx.is_finite() && gy.is_finite() && yaw.is_none_or(f64::is_finite)) {
            return stop(ControlStatus::BadGoal);
        }
        let pose = odom.value.pose;
        // A goal with a heading: once at the position, turn in place to it.
        // (Without one, the planner's own tolerance check decides, as ever.)
        if yaw.is_some() {
            match self.goal_checker.check(id, pose, (gx, gy), yaw) {
                GoalCheck::Far => {}
                GoalCheck::Turn { yaw_error } => {
                    let w = rotate_in_place(yaw_error, self.limits.w, self.a_w, self.period);
                    return ControlOutput {
                        command: Command { v: 0.0, w },
                        status: ControlStatus::TurningToGoal { yaw_error },
                        goal: Some(id),
                    };
                }
                GoalCheck::Reached => {
                    return ControlOutput {
                        command: Command::default(),
                        status: ControlStatus::Planned(PlanOutcome::GoalReached),
                        goal: Some(id),
                    };
                }
            }
        }
        self.planner.set_speed_cap(inputs.speed_cap());
        let g = pose.inverse_transform_point(Point2::new(gx, gy));
        // The reference task's path while it stays near a follow_path goal's
        // route (goal.route_corridor), else the route.
        let reference = inputs.reference.load();
        let route = inputs.route.load();
        let followed = match (reference.as_deref(), route.as_deref()) {
            (Some(r), Some(route))
                if !within_corridor(&r.points, &route.points, self.route_corridor) =>
            {
                Some(route)
            }
            (Some(r), _) => Some(r),
            (None, route) => route,
        };
        match followed {
            Some(path) => path.in_robot_frame(pose, &mut self.reference_robot),
            None => self.reference_robot.clear(),
        }
        let velocity = (odom.value.v, odom.value.w);
        let report = self.planner.plan(&PlanInput {
            map: &self.map,
            velocity,
            goal: (g.x, g.y),
            reference: &self.reference_robot,
        });
        self.last_plan = Some(LastPlan {
            velocity,
            goal: (g.x, g.y),
            report,
        });
        ControlOutput {
            command: report.outcome.command(),
            status: ControlStatus::Planned(report.outcome),
            goal: Some(id),
        }
    }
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
            Stamp::from_secs_f64(0.0),
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
        );
        slots.put_odom(
            Stamp::from_secs_f64(0.0),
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
            c.step(Stamp::from_secs_f64(0.1), &InputSlots::default())
                .status,
            ControlStatus::Stale(StaleInput::Scan)
        );
        // No goal yet: stand still.
        assert_eq!(
            c.step(Stamp::from_secs_f64(0.1), &slots).status,
            ControlStatus::NoGoal
        );
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        let out = c.step(Stamp::from_secs_f64(0.1), &slots);
        assert!(out.command.v > 0.0, "{out:?}");
        // One second later nothing new arrived: stale scan, zero velocity.
        let out = c.step(Stamp::from_secs_f64(1.1), &slots);
        assert_eq!(out.status, ControlStatus::Stale(StaleInput::Scan));
        assert_eq!(out.command, Command::default());
        slots.put_scan(
            Stamp::from_secs_f64(1.1),
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
        );
        assert_eq!(
            c.step(Stamp::from_secs_f64(1.1), &slots).status,
            ControlStatus::Stale(StaleInput::Odometry)
        );
    }

    #[test]
    fn reference_path_switches_to_q2_and_goal_reached_stops() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        assert!(!c.step(Stamp::from_secs_f64(0.0), &slots).used_reference());
        slots.put_reference(Some(ReferencePath::from_robot_frame(
            &[(2.5, -0.8)],
            Pose2::default(),
            "corridor",
        )));
        assert!(c.step(Stamp::from_secs_f64(0.0), &slots).used_reference());
        slots.put_goal(Stamp::from_secs_f64(0.0), (0.1, 0.0));
        assert_eq!(
            c.step(Stamp::from_secs_f64(0.0), &slots).status,
            ControlStatus::Planned(PlanOutcome::GoalReached)
        );
    }

    #[test]
    fn a_mostly_invalid_scan_is_no_scan_and_a_good_one_recovers() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        assert!(c.step(Stamp::from_secs_f64(0.1), &slots).command.v > 0.0);
        let good = scan(
            &corridor(1.5),
            Pose2::default(),
            &LidarModel::full_circle(720),
        );
        // A NaN storm: 600 of 720 beams without information.
        let mut storm = good.clone();
        storm.ranges[..600].fill(f32::NAN);
        slots.put_scan(Stamp::from_secs_f64(0.2), storm);
        let out = c.step(Stamp::from_secs_f64(0.2), &slots);
        assert!(
            matches!(
                out.status,
                ControlStatus::BadScan(ScanError::MostlyInvalid { invalid: 600, .. })
            ),
            "{out:?}"
        );
        assert_eq!(out.command, Command::default(), "stops within the period");
        // Ranges cut short (the angles imply 720 beams) and empty ones are no scan either.
        for ranges in [good.ranges[..200].to_vec(), vec![]] {
            let mut short = good.clone();
            short.ranges = ranges;
            slots.put_scan(Stamp::from_secs_f64(0.3), short);
            let out = c.step(Stamp::from_secs_f64(0.3), &slots);
            assert!(matches!(out.status, ControlStatus::BadScan(_)), "{out:?}");
            assert_eq!(out.command, Command::default());
        }
        // The fault clears: the next good scan drives again.
        slots.put_scan(Stamp::from_secs_f64(0.4), good);
        assert!(matches!(
            c.step(Stamp::from_secs_f64(0.4), &slots).status,
            ControlStatus::Planned(_)
        ));
    }

    #[test]
    fn a_goal_that_is_not_a_point_stops_the_robot() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        assert!(c.step(Stamp::from_secs_f64(0.1), &slots).command.v > 0.0);
        slots.put_goal(Stamp::from_secs_f64(0.1), (f64::NAN, 0.0));
        let out = c.step(Stamp::from_secs_f64(0.15), &slots);
        assert_eq!(out.status, ControlStatus::BadGoal);
        assert_eq!(out.command, Command::default());
    }

    #[test]
    fn odometry_that_jumps_stops_the_robot_until_it_is_consistent_again() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        let odom = |x: f64, y: f64| Odometry {
            pose: Pose2::new(x, y, 0.0),
            v: 0.2,
            w: 0.0,
        };
        let step = |c: &mut ControlLoop, t: f64| {
            slots.put_scan(
                Stamp::from_secs_f64(t),
                scan(
                    &corridor(1.5),
                    Pose2::default(),
                    &LidarModel::full_circle(720),
                ),
            );
            c.step(Stamp::from_secs_f64(t), &slots)
        };
        assert!(step(&mut c, 0.1).command.v > 0.0);
        // 1 m sideways 20 ms later (0.3 m/s at most): stopped in that step, naming it.
        slots.put_odom(Stamp::from_secs_f64(0.02), odom(0.0, 1.0));
        let out = step(&mut c, 0.12);
        assert_eq!(out.command, Command::default());
        let ControlStatus::OdometryJump(j) = out.status else {
            panic!("{out:?}");
        };
        assert!(
            (j.moved - 1.0).abs() < 1e-9 && (j.elapsed - 0.02).abs() < 1e-9,
            "{j:?}"
        );
        // Consistent odometry from the new pose: stopped for a second of it, then driving.
        for k in 1..10 {
            let t = 0.02 + 0.1 * k as f64;
            slots.put_odom(Stamp::from_secs_f64(t), odom(0.0, 1.0));
            let out = step(&mut c, t);
            assert!(
                matches!(out.status, ControlStatus::OdometryJump(_)),
                "{k}: {out:?}"
            );
            assert_eq!(out.command, Command::default());
        }
        slots.put_odom(Stamp::from_secs_f64(1.03), odom(0.0, 1.0));
        let out = step(&mut c, 1.03);
        assert!(matches!(out.status, ControlStatus::Planned(_)), "{out:?}");
    }

    #[test]
    fn a_stamp_from_the_future_is_stale() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        assert!(c.step(Stamp::from_secs_f64(0.1), &slots).command.v > 0.0);
        // The lidar driver's clock runs 2 s ahead: its scan is not fresh, it is broken.
        slots.put_scan(
            Stamp::from_secs_f64(2.1),
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
        );
        let out = c.step(Stamp::from_secs_f64(0.1), &slots);
        assert_eq!(out.status, ControlStatus::Stale(StaleInput::Scan));
        assert_eq!(out.command, Command::default());
    }

    #[test]
    fn commands_are_finite_and_within_velocity_and_acceleration_limits() {
        let platform = parse_platform("").expect("defaults are valid");
        let c = ControlLoop::new(&platform);
        let l = c.limits;
        let rest = Command::default();
        assert_eq!(
            l.apply(
                Command {
                    v: f64::NAN,
                    w: 0.1
                },
                rest
            ),
            rest
        );
        assert_eq!(
            l.apply(
                Command {
                    v: 0.1,
                    w: f64::INFINITY
                },
                rest
            ),
            rest
        );
        // From rest, one period (0.1 s) at 0.5 m/s² and 2 rad/s²: 0.05 m/s, 0.2 rad/s.
        let out = l.apply(Command { v: 5.0, w: -9.0 }, rest);
        assert!(
            (out.v - 0.05).abs() < 1e-12 && (out.w + 0.2).abs() < 1e-12,
            "{out:?}"
        );
        // Never beyond the platform's limits, however fast it already goes.
        let fast = Command { v: 0.3, w: 1.0 };
        let out = l.apply(Command { v: 9.0, w: 9.0 }, fast);
        assert_eq!(out, fast);
        // No reversing below min_linear_velocity = 0.
        assert_eq!(l.apply(Command { v: -0.2, w: 0.0 }, rest).v, 0.0);
    }

    #[test]
    fn at_a_goal_with_a_heading_the_robot_turns_in_place_until_it_faces_it() {
        let (mut c, slots) = setup();
        let id = slots.new_goal_id();
        // At the position (0.1 m off), facing 90° away from the goal's heading.
        slots.put_goal_pose(
            Stamp::from_secs_f64(0.0),
            Goal {
                position: (0.1, 0.0),
                yaw: Some(std::f64::consts::FRAC_PI_2),
                id,
            },
        );
        let out = c.step(Stamp::from_secs_f64(0.0), &slots);
        let ControlStatus::TurningToGoal { yaw_error } = out.status else {
            panic!("{out:?}");
        };
        assert!((yaw_error - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(out.goal, Some(id));
        assert!(
            out.command.v.abs() < 1e-12 && out.command.w > 0.0,
            "{out:?}"
        );
        // Facing it: reached.
        slots.put_odom(
            Stamp::from_secs_f64(0.05),
            Odometry {
                pose: Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2 - 0.1),
                v: 0.0,
                w: 0.0,
            },
        );
        let out = c.step(Stamp::from_secs_f64(0.05), &slots);
        assert_eq!(out.status, ControlStatus::Planned(PlanOutcome::GoalReached));
        assert_eq!(out.command, Command::default());
    }

    #[test]
    fn a_speed_cap_holds_from_the_next_step() {
        let (mut c, slots) = setup();
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        // Already at 0.2 m/s (odometry); capped at 0.1 m/s: at once, not after braking.
        slots.put_speed_cap(Some(0.1));
        for k in 0..5 {
            let out = c.step(Stamp::from_secs_f64(0.1 * k as f64), &slots);
            assert!(out.command.v <= 0.1 + 1e-12, "{k}: {out:?}");
        }
        slots.put_speed_cap(None);
        assert_eq!(slots.speed_cap(), None);
    }
}
