//! The goal in force and its outcome, whoever sent it (a `goal_pose`
//! message, a `navigate_to_pose` or a `follow_path` action): the goal's
//! frame brought into odom through the transform tree every period (so a
//! goal in `map` stays put in `map` when localisation corrects), the
//! progress and no-valid-control checks, and the end of the goal —
//! reached, failed (why), canceled or preempted — exactly once.
//!
//! Synchronous and side-independent: the robot calls it every control
//! period with the newest transform tree and control step; it writes the
//! goal (and a route's reference path) into the slots the control step reads.

use super::control::ControlStatus;
use super::realtime::StepOutput;
use super::slots::{Goal, InputSlots};
use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_core::goal::ProgressChecker;
use convoi_core::planner::PlanOutcome;
use convoi_core::reference::ReferencePath;
use convoi_core::tf::{TfBuffer, TfError, planar};
use convoi_core::time::Stamp;

/// Who sent a goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalOrigin {
    /// A `geometry_msgs/PoseStamped` on the goal topic (RViz, Foxglove).
    Topic,
    /// A `nav2_msgs/action/NavigateToPose` goal.
    NavigateToPose,
    /// A `nav2_msgs/action/FollowPath` goal.
    FollowPath,
    /// A `geometry_msgs/PoseStamped` a viewer of the live view published on
    /// the goal topic (`live.accept_goals`).
    LiveView,
}

impl GoalOrigin {
    /// How the logs name it.
    pub fn name(self) -> &'static str {
        match self {
            GoalOrigin::Topic => "goal topic",
            GoalOrigin::NavigateToPose => "navigate_to_pose",
            GoalOrigin::FollowPath => "follow_path",
            GoalOrigin::LiveView => "live view",
        }
    }
}

/// A goal as sent: a pose, or a route ending in one, in a TF frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalRequest {
    /// Who sent it.
    pub origin: GoalOrigin,
    /// The frame of `pose` and `route`.
    pub frame: String,
    /// The goal pose (a route's last pose).
    pub pose: Pose2,
    /// Whether to turn to `pose.yaw` at the goal.
    pub honour_yaw: bool,
    /// The route to follow to it (empty: none; the planner finds its way).
    pub route: Vec<(f64, f64)>,
}

/// Why a goal failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GoalFailure {
    /// The goal's frame cannot be brought into odom.
    #[error("{0}")]
    Transform(TfError),
    /// The robot did not move far enough for too long.
    #[error("no progress: moved less than {radius} m in {waited_s:.1} s")]
    NoProgress {
        /// The radius it had to leave.
        radius: f64,
        /// How long it did not.
        waited_s: f64,
    },
    /// The planner found no admissible motion for too long.
    #[error("no valid control: no admissible velocity for {for_s:.1} s")]
    NoValidControl {
        /// For how long.
        for_s: f64,
    },
    /// A route without poses, or with poses that are not points.
    #[error("invalid path: {0}")]
    InvalidPath(String),
}

/// How a goal ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// At the goal's position and heading.
    Reached,
    /// Failed; why.
    Failed(GoalFailure),
    /// Canceled by its sender.
    Canceled,
    /// Replaced by a newer goal.
    Preempted,
}

/// A goal that ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Ended {
    /// The goal's number ([`Goal::id`]).
    pub ticket: u64,
    /// Who sent it.
    pub origin: GoalOrigin,
    /// How it ended.
    pub outcome: Outcome,
    /// Seconds from its start.
    pub elapsed_s: f64,
}

/// A goal started.
#[derive(Debug, Clone, PartialEq)]
pub struct Started {
    /// Its number.
    pub ticket: u64,
    /// The goal it replaced, ended as preempted.
    pub preempted: Option<Ended>,
    /// It is the goal in force sent again by the topic: nothing changed.
    pub repeated: bool,
}

/// How the goal in force is going, for an action's feedback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalProgress {
    /// The robot's pose in the goal's frame.
    pub pose: Pose2,
    /// Seconds since the goal started.
    pub elapsed_s: f64,
    /// Metres still to go (along the route, if there is one).
    pub distance_remaining: f64,
    /// Seconds still to go at the current speed (0 when standing).
    pub time_remaining_s: f64,
    /// The robot's speed, m/s.
    pub speed: f64,
}

#[derive(Debug, Clone)]
struct Active {
    ticket: u64,
    request: GoalRequest,
    started: Stamp,
    /// Since when no admissible velocity was found, uninterrupted.
    plan_less_since: Option<Stamp>,
}

/// The goal in force: at most one.
#[derive(Debug)]
pub struct GoalManager {
    odom_frame: String,
    tolerance_s: f64,
    no_valid_control_s: f64,
    progress_radius: f64,
    progress_time_s: f64,
    progress: ProgressChecker,
    active: Option<Active>,
}

impl GoalManager {
    /// A manager with `platform`'s `[goal]` rules and frames.
    pub fn new(platform: &PlatformConfig) -> Self {
        let g = &platform.goal;
        Self {
            odom_frame: platform.ros.odom_frame.clone(),
            tolerance_s: g.transform_tolerance_s,
            no_valid_control_s: g.no_valid_control_s,
            progress_radius: g.progress_radius,
            progress_time_s: g.progress_time_s,
            progress: ProgressChecker::new(g.progress_radius, g.progress_time_s),
            active: None,
        }
    }

    /// The goal in force: its number, who sent it and the request.
    pub fn active(&self) -> Option<(u64, &GoalRequest)> {
        self.active.as_ref().map(|a| (a.ticket, &a.request))
    }

    /// `odom_T_frame`, fresh enough at `now`.
    fn odom_from(&self, frame: &str, tf: &TfBuffer, now: Stamp) -> Result<Pose2, TfError> {
        if frame == self.odom_frame {
            return Ok(Pose2::default());
        }
        let iso = tf.lookup_fresh(&self.odom_frame, frame, now, self.tolerance_s)?;
        Ok(planar(&iso))
    }

    /// A goal in a frame that moves with the robot (below odom: `base_link`,
    /// a sensor's) taken as given at the time it came, in odom, as Nav2
    /// does; a goal in a frame fixed in the world (odom, or above it: `map`)
    /// is kept in its frame and brought into odom every period.
    fn fixed_in_world(
        &self,
        mut request: GoalRequest,
        odom_t: Pose2,
        tf: &TfBuffer,
    ) -> GoalRequest {
        if request.frame == self.odom_frame || !tf.is_ancestor(&self.odom_frame, &request.frame) {
            return request;
        }
        request.pose = odom_t.compose(request.pose);
        for p in &mut request.route {
            let q = odom_t.transform_point(nalgebra::Point2::new(p.0, p.1));
            *p = (q.x, q.y);
        }
        request.frame = self.odom_frame.clone();
        request
    }

    /// `request` as it is kept while in force ([`Self::fixed_in_world`]) and
    /// its frame's pose in odom now.
    fn in_force(
        &self,
        request: GoalRequest,
        tf: &TfBuffer,
        now: Stamp,
    ) -> Result<(GoalRequest, Pose2), GoalFailure> {
        let odom_t = self
            .odom_from(&request.frame, tf, now)
            .map_err(GoalFailure::Transform)?;
        let kept = self.fixed_in_world(request, odom_t, tf);
        let odom_t = if kept.frame == self.odom_frame {
            Pose2::default()
        } else {
            odom_t
        };
        Ok((kept, odom_t))
    }

    /// Writes goal `ticket` (and its route) into the slots in odom.
    fn put(
        &self,
        request: &GoalRequest,
        ticket: u64,
        odom_t: Pose2,
        now: Stamp,
        slots: &InputSlots,
    ) {
        let pose = odom_t.compose(request.pose);
        slots.put_goal_pose(
            now,
            Goal {
                position: (pose.x, pose.y),
                yaw: request.honour_yaw.then_some(pose.yaw),
                id: ticket,
            },
        );
        if !request.route.is_empty() {
            let robot = slots
                .odom
                .load()
                .as_deref()
                .map_or(Pose2::default(), |o| o.value.pose);
            let odom_route: Vec<(f64, f64)> = request
                .route
                .iter()
                .map(|&(x, y)| {
                    let p = odom_t.transform_point(nalgebra::Point2::new(x, y));
                    (p.x, p.y)
                })
                .collect();
            slots.put_route(Some(ReferencePath {
                points: route_window(&odom_route, (robot.x, robot.y)),
                capture_pose: robot,
                context: request.origin.name().into(),
                extrapolated: 0,
            }));
        }
    }

    fn end(&mut self, outcome: Outcome, now: Stamp, slots: &InputSlots) -> Option<Ended> {
        let a = self.active.take()?;
        slots.clear_goal();
        if !a.request.route.is_empty() {
            slots.put_route(None);
        }
        Some(Ended {
            ticket: a.ticket,
            origin: a.request.origin,
            outcome,
            elapsed_s: now.seconds_since(a.started),
        })
    }

    /// Starts `request` at `now`: refused (with why) when its frame cannot
    /// be brought into odom now or its route is not a route; else it is in
    /// force, and the goal it replaced, if any, has ended as preempted.
    pub fn start(
        &mut self,
        request: GoalRequest,
        now: Stamp,
        tf: &TfBuffer,
        slots: &InputSlots,
    ) -> Result<Started, GoalFailure> {
        if !request.pose.is_finite()
            || request
                .route
                .iter()
                .any(|p| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(GoalFailure::InvalidPath("a pose that is not finite".into()));
        }
        // The same goal again from the topic (a publisher that repeats it)
        // is the goal in force, not a new one.
        if let Some(a) = &self.active
            && request.origin == GoalOrigin::Topic
            && a.request.origin == GoalOrigin::Topic
            && a.request.frame == request.frame
            && a.request.pose == request.pose
            && a.request.honour_yaw == request.honour_yaw
        {
            return Ok(Started {
                ticket: a.ticket,
                preempted: None,
                repeated: true,
            });
        }
        let (request, odom_t) = self.in_force(request, tf, now)?;
        let preempted = self.end(Outcome::Preempted, now, slots);
        let ticket = slots.new_goal_id();
        self.put(&request, ticket, odom_t, now, slots);
        self.progress.reset();
        self.active = Some(Active {
            ticket,
            request,
            started: now,
            plan_less_since: None,
        });
        Ok(Started {
            ticket,
            preempted,
            repeated: false,
        })
    }

    /// Replaces the route (and goal pose, in `route`'s frame; its origin
    /// and heading rule stay the goal's) of goal `ticket` without a stop,
    /// as Nav2's navigator sends a new path on the same goal; `false` when
    /// that goal is not in force.
    pub fn replace_route(
        &mut self,
        ticket: u64,
        route: GoalRequest,
        now: Stamp,
        tf: &TfBuffer,
        slots: &InputSlots,
    ) -> Result<bool, GoalFailure> {
        let Some(a) = self.active.as_ref().filter(|a| a.ticket == ticket) else {
            return Ok(false);
        };
        let mut request = a.request.clone();
        request.frame = route.frame;
        request.pose = route.pose;
        request.route = route.route;
        let (request, odom_t) = self.in_force(request, tf, now)?;
        self.put(&request, ticket, odom_t, now, slots);
        if let Some(a) = self.active.as_mut() {
            a.request = request;
        }
        Ok(true)
    }

    /// Cancels goal `ticket` (`None`: whichever is in force): the robot stops
    /// at the next control step.
    pub fn cancel(&mut self, ticket: Option<u64>, now: Stamp, slots: &InputSlots) -> Option<Ended> {
        let a = self.active.as_ref()?;
        if ticket.is_some_and(|t| t != a.ticket) {
            return None;
        }
        self.end(Outcome::Canceled, now, slots)
    }

    /// One period at `now`: the goal brought into odom again through the
    /// newest transforms, then judged on the newest control step (`step`):
    /// reached, failed, or going on.
    pub fn period(
        &mut self,
        now: Stamp,
        tf: &TfBuffer,
        slots: &InputSlots,
        step: Option<&StepOutput>,
    ) -> Option<Ended> {
        let a = self.active.as_ref()?;
        let (ticket, frame) = (a.ticket, a.request.frame.clone());
        let odom_t = match self.odom_from(&frame, tf, now) {
            Ok(t) => t,
            Err(e) => return self.end(Outcome::Failed(GoalFailure::Transform(e)), now, slots),
        };
        let request = a.request.clone();
        self.put(&request, ticket, odom_t, now, slots);
        let step = step.filter(|s| s.output.goal == Some(ticket))?;
        match step.output.status {
            ControlStatus::Planned(PlanOutcome::GoalReached) => {
                return self.end(Outcome::Reached, now, slots);
            }
            ControlStatus::Planned(PlanOutcome::NoAdmissible { .. }) => {
                let since = *self
                    .active
                    .as_mut()?
                    .plan_less_since
                    .get_or_insert(step.stamp);
                let for_s = now.seconds_since(since);
                if for_s >= self.no_valid_control_s {
                    return self.end(
                        Outcome::Failed(GoalFailure::NoValidControl { for_s }),
                        now,
                        slots,
                    );
                }
            }
            ControlStatus::TurningToGoal { .. } => {
                // Turning in place at the goal is progress of its own kind.
                self.progress.reset();
                self.active.as_mut()?.plan_less_since = None;
                return None;
            }
            _ => self.active.as_mut()?.plan_less_since = None,
        }
        let Some(pose) = slots.odom.load().as_deref().map(|o| o.value.pose) else {
            // No odometry at all: no progress can be made (or seen).
            let waited_s = now.seconds_since(self.active.as_ref()?.started);
            if waited_s > self.progress_time_s {
                let radius = self.progress_radius;
                return self.end(
                    Outcome::Failed(GoalFailure::NoProgress { radius, waited_s }),
                    now,
                    slots,
                );
            }
            return None;
        };
        if let Err(waited_s) = self.progress.check(pose, now) {
            let radius = self.progress_radius;
            return self.end(
                Outcome::Failed(GoalFailure::NoProgress { radius, waited_s }),
                now,
                slots,
            );
        }
        None
    }

    /// How the goal in force is going, in its frame.
    pub fn progress(&self, now: Stamp, tf: &TfBuffer, slots: &InputSlots) -> Option<GoalProgress> {
        let a = self.active.as_ref()?;
        let odom = slots.odom.load();
        let odom = odom.as_deref()?;
        let frame_t_odom = self.odom_from(&a.request.frame, tf, now).ok()?.inverse();
        let pose = frame_t_odom.compose(odom.value.pose);
        let goal = a.request.pose;
        let distance_remaining = route_remaining(&a.request.route, (pose.x, pose.y))
            .unwrap_or_else(|| (goal.x - pose.x).hypot(goal.y - pose.y));
        let speed = odom.value.v.abs();
        let time_remaining_s = if speed > 0.01 {
            distance_remaining / speed
        } else {
            0.0
        };
        Some(GoalProgress {
            pose,
            elapsed_s: now.seconds_since(a.started),
            distance_remaining,
            time_remaining_s,
            speed,
        })
    }
}

/// Route points the control step is given at most: its reference buffer
/// holds 64 without allocating, and 60 points 0.25 m apart reach 15 m ahead.
pub const ROUTE_POINTS: usize = 60;

/// Points of a route this far apart at least (a Nav2 path has one every 5 cm).
const ROUTE_SPACING: f64 = 0.25;

/// The stretch of `route` ahead of the robot at `from`: from the point
/// nearest it, thinned to [`ROUTE_SPACING`], at most [`ROUTE_POINTS`], the
/// route's end kept when it is within reach.
pub fn route_window(route: &[(f64, f64)], from: (f64, f64)) -> Vec<(f64, f64)> {
    let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let Some(nearest) =
        (0..route.len()).min_by(|&i, &j| dist(route[i], from).total_cmp(&dist(route[j], from)))
    else {
        return Vec::new();
    };
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(ROUTE_POINTS);
    for &p in &route[nearest..] {
        if out.len() == ROUTE_POINTS {
            return out;
        }
        if out.last().is_none_or(|&q| dist(p, q) >= ROUTE_SPACING) {
            out.push(p);
        }
    }
    if let Some(&end) = route.last()
        && out.last() != Some(&end)
    {
        if out.len() == ROUTE_POINTS {
            out.pop();
        }
        out.push(end);
    }
    out
}

/// Whether every point of `path` lies within `corridor` metres of the
/// polyline `route` (a VLM's answered path that stays near a follow_path
/// route is followed; one that leaves it is not). Allocates nothing.
pub fn within_corridor(path: &[(f64, f64)], route: &[(f64, f64)], corridor: f64) -> bool {
    let to_segment = |p: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
    };
    path.iter().all(|&p| match route {
        [] => false,
        [only] => (p.0 - only.0).hypot(p.1 - only.1) <= corridor,
        _ => route
            .windows(2)
            .any(|w| to_segment(p, w[0], w[1]) <= corridor),
    })
}

/// The goal the reference task steers its queries by: with a route in
/// force, the first route point past the one nearest the robot at `from`
/// that is beyond `d_thresh` of it (its
/// last point when none is that far), else the goal's position.
pub fn query_goal(slots: &InputSlots, from: (f64, f64), d_thresh: f64) -> Option<(f64, f64)> {
    if let Some(route) = slots.route.load().as_deref() {
        let d = |p: &(f64, f64)| (p.0 - from.0).hypot(p.1 - from.1);
        let nearest = (0..route.points.len())
            .min_by(|&i, &j| d(&route.points[i]).total_cmp(&d(&route.points[j])))
            .unwrap_or(0);
        let beyond = route.points[nearest..]
            .iter()
            .find(|p| d(p) > d_thresh)
            .or(route.points.last());
        if let Some(&p) = beyond {
            return Some(p);
        }
    }
    slots.goal.load().as_deref().map(|g| g.value.position)
}

/// The length of `route` from its point nearest `from` to its end, plus
/// the way to that point (`None` for no route).
fn route_remaining(route: &[(f64, f64)], from: (f64, f64)) -> Option<f64> {
    let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let nearest =
        (0..route.len()).min_by(|&i, &j| dist(route[i], from).total_cmp(&dist(route[j], from)))?;
    let along: f64 = route[nearest..].windows(2).map(|w| dist(w[0], w[1])).sum();
    Some(dist(from, route[nearest]) + along)
}

#[cfg(test)]
mod tests;
