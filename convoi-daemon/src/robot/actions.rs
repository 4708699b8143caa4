//! Nav2's actions on the goal task: `navigate_to_pose`
//! (`nav2_msgs/action/NavigateToPose`, convoi as the whole navigator) and
//! `follow_path` (`nav2_msgs/action/FollowPath`, convoi where Nav2's
//! controller server sits). Each action goal is one more goal of the
//! [`GoalManager`]: a newer goal of either kind (or of the goal topic)
//! preempts it, and it ends with a result whose `error_code` and
//! `error_msg` say why. As Nav2's servers do, a preempted goal is aborted
//! with an empty result; a new `follow_path` goal while one runs is a new
//! path on the same goal: the robot drives on without a stop.

use crate::pipeline::goals::{
    Ended, GoalFailure, GoalManager, GoalOrigin, GoalRequest, Outcome, Started,
};
use crate::pipeline::slots::InputSlots;
use convoi_core::config::PlatformConfig;
use convoi_core::tf::TfBuffer;
use convoi_core::time::Stamp;
use convoi_ros::action::{ActionEvent, ActionServer, GoalId};
use convoi_ros::convert;
use convoi_ros::msgs::{
    Duration, FollowPath, FollowPathFeedback, FollowPathResult, NavigateToPose,
    NavigateToPoseFeedback, NavigateToPoseResult, PoseStamped,
};
use convoi_ros::node::{NodeError, RosNode};
use std::collections::HashMap;

/// The `error_code` of a failed goal: FollowPath's codes (Jazzy), which
/// bt_navigator passes on as NavigateToPose's `error_code` when its
/// controller fails.
pub fn error_code(why: &GoalFailure) -> u16 {
    match why {
        GoalFailure::Transform(_) => FollowPathResult::TF_ERROR,
        GoalFailure::NoProgress { .. } => FollowPathResult::FAILED_TO_MAKE_PROGRESS,
        GoalFailure::NoValidControl { .. } => FollowPathResult::NO_VALID_CONTROL,
        GoalFailure::InvalidPath(_) => FollowPathResult::INVALID_PATH,
    }
}

/// How an action goal ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum End {
    Succeed,
    Abort,
    Cancel,
}

/// Which server a goal came through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Server {
    Navigate,
    Follow,
}

/// The two action servers and which of their goals is which manager goal.
pub struct ActionBridge {
    navigate: Option<ActionServer<NavigateToPose>>,
    follow: Option<ActionServer<FollowPath>>,
    /// Manager goal number → the action goal it is.
    goals: HashMap<u64, (Server, GoalId)>,
    honour_yaw: bool,
    periods: u64,
}

/// Feedback every this many periods (10 Hz control: 5 Hz).
const FEEDBACK_EVERY: u64 = 2;

fn duration(s: f64) -> Duration {
    let s = s.max(0.0);
    Duration {
        sec: s.floor().min(f64::from(i32::MAX)) as i32,
        nanosec: ((s - s.floor()) * 1e9).min(999_999_999.0) as u32,
    }
}

impl ActionBridge {
    /// The servers `[ros]` names (an empty name: that server is off),
    /// their request loops on `rt`.
    pub fn create(
        node: &mut RosNode,
        platform: &PlatformConfig,
        rt: &tokio::runtime::Handle,
    ) -> Result<Self, NodeError> {
        let ros = &platform.ros;
        let spawn_error = |name: &str, e: convoi_ros::action::ActionError| NodeError::Topic {
            topic: name.to_string(),
            message: e.to_string(),
        };
        let navigate = if ros.navigate_to_pose_action.is_empty() {
            None
        } else {
            let s =
                node.action_server::<NavigateToPose>(&ros.navigate_to_pose_action, |_| Ok(()))?;
            s.spawn(rt)
                .map_err(|e| spawn_error(&ros.navigate_to_pose_action, e))?;
            Some(s)
        };
        let follow = if ros.follow_path_action.is_empty() {
            None
        } else {
            let s = node.action_server::<FollowPath>(&ros.follow_path_action, |_| Ok(()))?;
            s.spawn(rt)
                .map_err(|e| spawn_error(&ros.follow_path_action, e))?;
            Some(s)
        };
        Ok(Self {
            navigate,
            follow,
            goals: HashMap::new(),
            honour_yaw: !platform.goal.ignore_yaw,
            periods: 0,
        })
    }

    /// A goal ended (whoever ended it): its action goal gets its result.
    pub fn ended(&mut self, e: &Ended) {
        let Some((server, id)) = self.goals.remove(&e.ticket) else {
            return;
        };
        let (end, code, msg) = match &e.outcome {
            Outcome::Reached => (End::Succeed, 0, String::new()),
            Outcome::Canceled => (End::Cancel, 0, String::new()),
            Outcome::Preempted => (End::Abort, 0, "preempted by a newer goal".to_string()),
            Outcome::Failed(why) => (End::Abort, error_code(why), why.to_string()),
        };
        self.send_end(server, id, end, code, msg);
    }

    /// Ends action goal `id` of `server` with a result of `code` and `msg`
    /// (a cancel the protocol does not allow, without a cancel request,
    /// becomes an abort).
    fn send_end(&self, server: Server, id: GoalId, end: End, code: u16, msg: String) {
        fn finish<A: convoi_ros::msgs::RosAction>(
            s: &ActionServer<A>,
            id: GoalId,
            end: End,
            r: A::Result,
        ) -> Result<(), convoi_ros::action::ActionError> {
            match end {
                End::Succeed => s.succeed(id, r),
                End::Abort => s.abort(id, r),
                End::Cancel => s.canceled(id, r.clone()).or_else(|_| s.abort(id, r)),
            }
        }
        let sent = match server {
            Server::Navigate => self.navigate.as_ref().map(|s| {
                let r = NavigateToPoseResult {
                    error_code: code,
                    error_msg: msg,
                };
                finish(s, id, end, r)
            }),
            Server::Follow => self.follow.as_ref().map(|s| {
                let r = FollowPathResult {
                    error_code: code,
                    error_msg: msg,
                    ..FollowPathResult::default()
                };
                finish(s, id, end, r)
            }),
        };
        if let Some(Err(err)) = sent {
            tracing::warn!("action result: {err}");
        }
    }

    /// The goal number of action goal `id`, if it is one of the manager's.
    fn ticket_of(&self, id: GoalId) -> Option<u64> {
        self.goals
            .iter()
            .find(|(_, (_, g))| *g == id)
            .map(|(t, _)| *t)
    }

    /// Takes the servers' new goals and cancel requests into `manager`, and
    /// sends the running goal's feedback; returns the goals that ended.
    pub fn poll(
        &mut self,
        manager: &mut GoalManager,
        now: Stamp,
        tf: &TfBuffer,
        slots: &InputSlots,
    ) -> Vec<Ended> {
        let mut ended = Vec::new();
        while let Some(event) = self.navigate.as_ref().and_then(|s| s.poll_event()) {
            match event {
                ActionEvent::NewGoal { id, goal } => {
                    let request = convert::pose2(&goal.pose.pose, "NavigateToPose.pose.pose")
                        .map(|pose| GoalRequest {
                            origin: GoalOrigin::NavigateToPose,
                            frame: goal.pose.header.frame_id.clone(),
                            pose,
                            honour_yaw: self.honour_yaw,
                            route: Vec::new(),
                        })
                        .map_err(|e| GoalFailure::InvalidPath(e.to_string()));
                    self.start(
                        Server::Navigate,
                        id,
                        request,
                        manager,
                        now,
                        tf,
                        slots,
                        &mut ended,
                    );
                }
                ActionEvent::CancelRequested { id } => {
                    self.cancel(Server::Navigate, id, manager, now, slots, &mut ended)
                }
            }
        }
        while let Some(event) = self.follow.as_ref().and_then(|s| s.poll_event()) {
            match event {
                ActionEvent::NewGoal { id, goal } => {
                    let request = route_request(&goal.path, self.honour_yaw);
                    // A new path while a follow_path goal runs: the same goal, a new route.
                    let running = manager
                        .active()
                        .filter(|(_, r)| r.origin == GoalOrigin::FollowPath)
                        .map(|(t, _)| t);
                    if let (Some(ticket), Ok(r)) = (running, &request) {
                        match manager.replace_route(ticket, r.clone(), now, tf, slots) {
                            Ok(true) => {
                                if let Some((_, old)) =
                                    self.goals.insert(ticket, (Server::Follow, id))
                                {
                                    self.send_end(
                                        Server::Follow,
                                        old,
                                        End::Abort,
                                        0,
                                        String::new(),
                                    );
                                }
                                continue;
                            }
                            Ok(false) => {}
                            Err(why) => {
                                self.send_end(
                                    Server::Follow,
                                    id,
                                    End::Abort,
                                    error_code(&why),
                                    why.to_string(),
                                );
                                tracing::info!("follow_path: new path refused: {why}");
                                continue;
                            }
                        }
                    }
                    self.start(
                        Server::Follow,
                        id,
                        request,
                        manager,
                        now,
                        tf,
                        slots,
                        &mut ended,
                    );
                }
                ActionEvent::CancelRequested { id } => {
                    self.cancel(Server::Follow, id, manager, now, slots, &mut ended)
                }
            }
        }
        self.periods += 1;
        if self.periods.is_multiple_of(FEEDBACK_EVERY) {
            self.feedback(manager, now, tf, slots);
        }
        ended
    }

    #[allow(clippy::too_many_arguments)]
    fn start(
        &mut self,
        server: Server,
        id: GoalId,
        request: Result<GoalRequest, GoalFailure>,
        manager: &mut GoalManager,
        now: Stamp,
        tf: &TfBuffer,
        slots: &InputSlots,
        ended: &mut Vec<Ended>,
    ) {
        let origin = match server {
            Server::Navigate => GoalOrigin::NavigateToPose,
            Server::Follow => GoalOrigin::FollowPath,
        };
        match request.and_then(|r| manager.start(r, now, tf, slots)) {
            Ok(Started {
                ticket, preempted, ..
            }) => {
                if let Some(p) = preempted {
                    self.ended(&p);
                    ended.push(p);
                }
                self.goals.insert(ticket, (server, id));
                if let Some((_, r)) = manager.active() {
                    tracing::info!(
                        goal = ticket,
                        "new goal ({}): ({:.2}, {:.2}) heading {:.0}° in {}{}",
                        origin.name(),
                        r.pose.x,
                        r.pose.y,
                        r.pose.yaw.to_degrees(),
                        r.frame,
                        if r.route.is_empty() {
                            String::new()
                        } else {
                            format!(", a route of {} poses", r.route.len())
                        }
                    );
                }
            }
            Err(why) => {
                tracing::info!("goal aborted ({}, at once): {why}", origin.name());
                self.send_end(server, id, End::Abort, error_code(&why), why.to_string());
            }
        }
    }

    fn cancel(
        &mut self,
        server: Server,
        id: GoalId,
        manager: &mut GoalManager,
        now: Stamp,
        slots: &InputSlots,
        ended: &mut Vec<Ended>,
    ) {
        match self
            .ticket_of(id)
            .and_then(|t| manager.cancel(Some(t), now, slots))
        {
            Some(e) => {
                self.ended(&e);
                ended.push(e);
            }
            // Not (or no longer) the manager's: canceled all the same.
            None => self.send_end(server, id, End::Cancel, 0, String::new()),
        }
    }

    fn feedback(&self, manager: &GoalManager, now: Stamp, tf: &TfBuffer, slots: &InputSlots) {
        let Some((ticket, request)) = manager.active() else {
            return;
        };
        let Some(&(server, id)) = self.goals.get(&ticket) else {
            return;
        };
        let Some(p) = manager.progress(now, tf, slots) else {
            return;
        };
        let sent = match server {
            Server::Navigate => self.navigate.as_ref().map(|s| {
                s.feedback(
                    id,
                    NavigateToPoseFeedback {
                        current_pose: PoseStamped {
                            header: convert::header(now, &request.frame),
                            pose: convert::pose3(p.pose),
                        },
                        navigation_time: duration(p.elapsed_s),
                        estimated_time_remaining: duration(p.time_remaining_s),
                        number_of_recoveries: 0,
                        distance_remaining: p.distance_remaining as f32,
                    },
                )
            }),
            Server::Follow => self.follow.as_ref().map(|s| {
                s.feedback(
                    id,
                    FollowPathFeedback {
                        distance_to_goal: p.distance_remaining as f32,
                        speed: p.speed as f32,
                    },
                )
            }),
        };
        if let Some(Err(e)) = sent {
            tracing::debug!("action feedback: {e}");
        }
    }
}

/// A `nav_msgs/Path` as a route goal: in the path's frame, to its last pose.
fn route_request(
    path: &convoi_ros::msgs::Path,
    honour_yaw: bool,
) -> Result<GoalRequest, GoalFailure> {
    let last = path
        .poses
        .last()
        .ok_or_else(|| GoalFailure::InvalidPath("the path has no poses".into()))?;
    let pose = convert::pose2(&last.pose, "FollowPath.path.poses[-1].pose")
        .map_err(|e| GoalFailure::InvalidPath(e.to_string()))?;
    let mut route = Vec::with_capacity(path.poses.len());
    for (i, p) in path.poses.iter().enumerate() {
        let (x, y) = (p.pose.position.x, p.pose.position.y);
        if !(x.is_finite() && y.is_finite()) {
            return Err(GoalFailure::InvalidPath(format!(
                "poses[{i}] is not a finite point"
            )));
        }
        route.push((x, y));
    }
    Ok(GoalRequest {
        origin: GoalOrigin::FollowPath,
        frame: path.header.frame_id.clone(),
        pose,
        honour_yaw,
        route,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use convoi_ros::msgs::{Path, Pose};

    fn pose_at(x: f64, y: f64) -> PoseStamped {
        let mut p = PoseStamped::default();
        p.pose.position.x = x;
        p.pose.position.y = y;
        p.pose.orientation.w = 1.0;
        p
    }

    #[test]
    fn a_path_is_a_route_to_its_last_pose_or_an_invalid_path() {
        let mut path = Path::default();
        path.header.frame_id = "map".into();
        assert_eq!(
            route_request(&path, true).map(|_| ()),
            Err(GoalFailure::InvalidPath("the path has no poses".into()))
        );
        path.poses = vec![pose_at(0.0, 0.0), pose_at(2.0, 0.0), pose_at(2.0, 2.0)];
        let r = route_request(&path, true).unwrap();
        assert_eq!((r.frame.as_str(), r.route.len()), ("map", 3));
        assert_eq!((r.pose.x, r.pose.y), (2.0, 2.0));
        path.poses[1].pose = Pose {
            position: convoi_ros::msgs::Point {
                x: f64::NAN,
                y: 0.0,
                z: 0.0,
            },
            ..Pose::default()
        };
        let e = route_request(&path, true).map(|_| ()).unwrap_err();
        assert_eq!(error_code(&e), FollowPathResult::INVALID_PATH);
        assert!(e.to_string().contains("poses[1]"), "{e}");
    }

    #[test]
    fn failures_carry_follow_paths_error_codes() {
        let stale = GoalFailure::Transform(convoi_core::tf::TfError::Stale {
            target: "odom".into(),
            source_frame: "map".into(),
            age_s: 2.0,
            tolerance_s: 1.0,
        });
        assert_eq!(error_code(&stale), 102);
        let stuck = GoalFailure::NoProgress {
            radius: 0.5,
            waited_s: 10.1,
        };
        assert_eq!(error_code(&stuck), 105);
        assert_eq!(error_code(&GoalFailure::NoValidControl { for_s: 5.0 }), 106);
        assert_eq!(
            duration(1.25),
            Duration {
                sec: 1,
                nanosec: 250_000_000
            }
        );
        assert_eq!(duration(-3.0), Duration { sec: 0, nanosec: 0 });
    }
}
