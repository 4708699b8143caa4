//! The goal task: one task on the I/O runtime that owns the goal in force
//! ([`GoalManager`]) and hears everyone who sends or ends one — the goal
//! topic, and the actions — every control period bringing the goal into
//! odom through the newest transforms and judging it on the newest control
//! step. Every outcome is one INFO line: reached, failed (why), canceled,
//! preempted.

use super::actions::ActionBridge;
use super::clock::ros_now;
use super::outputs::CmdVelStats;
use super::tf_listener::SharedTf;
use crate::pipeline::goals::{
    Ended, GoalFailure, GoalManager, GoalOrigin, GoalRequest, Outcome, Started,
};
use crate::pipeline::slots::InputSlots;
use convoi_core::config::PlatformConfig;
use convoi_core::time::Stamp;
use std::sync::{Arc, PoisonError};
use std::time::Duration;
use tokio::runtime::Handle;
use tokio::sync::{mpsc, oneshot};

/// Goals waiting for the task, at most (a flood of goal messages drops the excess).
const QUEUE: usize = 32;

/// What the task is asked to do.
#[derive(Debug)]
pub enum GoalCommand {
    /// Start a goal; the reply says its number, or why it was refused.
    Start {
        /// The goal.
        request: GoalRequest,
        /// Where to say how it went (`None`: only the log).
        reply: Option<oneshot::Sender<Result<u64, GoalFailure>>>,
        /// Where to say how it ended.
        ended: Option<oneshot::Sender<Ended>>,
    },
    /// A new route for goal `ticket`, without a stop (`route`'s frame,
    /// pose and points).
    ReplaceRoute {
        /// The goal.
        ticket: u64,
        /// The new route.
        route: GoalRequest,
    },
    /// Cancel goal `ticket` (`None`: whatever is in force).
    Cancel {
        /// The goal.
        ticket: Option<u64>,
    },
}

/// How to reach the goal task.
#[derive(Debug, Clone)]
pub struct GoalTaskHandle {
    tx: mpsc::Sender<GoalCommand>,
}

impl GoalTaskHandle {
    /// Sends `command` without waiting; `false` when the queue is full or
    /// the task is gone.
    pub fn send(&self, command: GoalCommand) -> bool {
        self.tx.try_send(command).is_ok()
    }
}

/// What the goal task reads.
pub struct GoalTaskInputs {
    /// The pipeline's slots (odometry in, goal and route out).
    pub slots: Arc<InputSlots>,
    /// The transform tree.
    pub tf: SharedTf,
    /// The cmd_vel thread's counters: its newest control step.
    pub cmd_vel: Arc<CmdVelStats>,
}

/// Starts the goal task on `rt`, judging every `period`; the task's handle
/// (it holds the action servers: the node adopts it).
pub fn spawn(
    rt: &Handle,
    platform: &PlatformConfig,
    inputs: GoalTaskInputs,
    actions: Option<ActionBridge>,
    period: Duration,
) -> (GoalTaskHandle, tokio::task::JoinHandle<()>) {
    let (tx, rx) = mpsc::channel(QUEUE);
    let manager = GoalManager::new(platform);
    let odom_frame = platform.ros.odom_frame.clone();
    let base_frame = platform.ros.base_frame.clone();
    let task = rt.spawn(run(
        manager, actions, inputs, rx, period, odom_frame, base_frame,
    ));
    (GoalTaskHandle { tx }, task)
}

/// Logs how a goal ended, as one INFO line.
pub fn log_ended(e: &Ended) {
    let origin = e.origin.name();
    let t = e.elapsed_s;
    match &e.outcome {
        Outcome::Reached => {
            tracing::info!(goal = e.ticket, "goal reached ({origin}, after {t:.1} s)")
        }
        Outcome::Failed(why) => {
            tracing::info!(
                goal = e.ticket,
                "goal aborted ({origin}, after {t:.1} s): {why}"
            )
        }
        Outcome::Canceled => {
            tracing::info!(goal = e.ticket, "goal canceled ({origin}, after {t:.1} s)")
        }
        Outcome::Preempted => tracing::info!(
            goal = e.ticket,
            "goal preempted by a newer goal ({origin}, after {t:.1} s)"
        ),
    }
}

/// Logs how a goal ended and tells whoever waits for it (its action client too).
fn finish(
    ended: Ended,
    waiting: &mut Option<(u64, oneshot::Sender<Ended>)>,
    actions: &mut Option<ActionBridge>,
) {
    log_ended(&ended);
    if let Some(a) = actions.as_mut() {
        a.ended(&ended);
    }
    if let Some((ticket, tx)) = waiting.take() {
        if ticket == ended.ticket {
            let _ = tx.send(ended);
        } else {
            *waiting = Some((ticket, tx));
        }
    }
}

async fn run(
    mut manager: GoalManager,
    mut actions: Option<ActionBridge>,
    inputs: GoalTaskInputs,
    mut rx: mpsc::Receiver<GoalCommand>,
    period: Duration,
    odom_frame: String,
    base_frame: String,
) {
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut waiting: Option<(u64, oneshot::Sender<Ended>)> = None;
    let mut last_odom = Stamp::ZERO;
    loop {
        tokio::select! {
            _ = tick.tick() => {
                let now = ros_now();
                let mut tf = inputs.tf.lock().unwrap_or_else(PoisonError::into_inner);
                // The odometry is odom → base_link in the tree too (a base
                // driver that publishes no /tf still places base-frame goals).
                if let Some(o) = inputs.slots.odom.load().as_deref()
                    && o.stamp != last_odom
                {
                    last_odom = o.stamp;
                    let p = o.value.pose;
                    let iso = nalgebra::Isometry3::from_parts(
                        nalgebra::Translation3::new(p.x, p.y, 0.0),
                        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw),
                    );
                    let _ = tf.set_transform(&odom_frame, &base_frame, o.stamp, iso, false);
                }
                // The actions' new goals and cancels (their results sent there).
                if let Some(a) = actions.as_mut() {
                    for e in a.poll(&mut manager, now, &tf, &inputs.slots) {
                        log_ended(&e);
                    }
                }
                let step = inputs.cmd_vel.last.load();
                if let Some(ended) = manager.period(now, &tf, &inputs.slots, step.as_deref()) {
                    drop(tf);
                    finish(ended, &mut waiting, &mut actions);
                }
            }
            command = rx.recv() => {
                let Some(command) = command else { break };
                let now = ros_now();
                let tf = inputs.tf.lock().unwrap_or_else(PoisonError::into_inner);
                match command {
                    GoalCommand::Start { request, reply, ended } => {
                        let origin = request.origin;
                        let (frame, pose) = (request.frame.clone(), request.pose);
                        let started = manager.start(request, now, &tf, &inputs.slots);
                        drop(tf);
                        match started {
                            Ok(Started { ticket, repeated: true, .. }) => {
                                // The goal in force, sent again by the topic.
                                if let Some(r) = reply {
                                    let _ = r.send(Ok(ticket));
                                }
                            }
                            Ok(Started { ticket, preempted, .. }) => {
                                if let Some(p) = preempted {
                                    finish(p, &mut waiting, &mut actions);
                                }
                                tracing::info!(
                                    goal = ticket,
                                    "new goal ({}): ({:.2}, {:.2}) heading {:.0}° in {frame}",
                                    origin.name(), pose.x, pose.y, pose.yaw.to_degrees()
                                );
                                if let Some(tx) = ended {
                                    waiting = Some((ticket, tx));
                                }
                                if let Some(r) = reply {
                                    let _ = r.send(Ok(ticket));
                                }
                            }
                            Err(why) => {
                                tracing::info!("goal refused ({}): {why}", origin.name());
                                if let Some(r) = reply {
                                    let _ = r.send(Err(why));
                                }
                            }
                        }
                    }
                    GoalCommand::ReplaceRoute { ticket, route } => {
                        let replaced = manager.replace_route(ticket, route, now, &tf, &inputs.slots);
                        drop(tf);
                        if let Err(why) = replaced {
                            let ended = manager.cancel(Some(ticket), now, &inputs.slots).map(|mut e| {
                                e.outcome = Outcome::Failed(why);
                                e
                            });
                            if let Some(e) = ended {
                                finish(e, &mut waiting, &mut actions);
                            }
                        }
                    }
                    GoalCommand::Cancel { ticket } => {
                        drop(tf);
                        if let Some(e) = manager.cancel(ticket, now, &inputs.slots) {
                            finish(e, &mut waiting, &mut actions);
                        }
                    }
                }
            }
        }
    }
}

/// A goal from the goal topic as a request (its frame as given; a frame
/// fixed in the world is followed, one that moves with the robot is taken
/// as it was when the goal came).
pub fn topic_goal(
    msg: &convoi_ros::msgs::PoseStamped,
    honour_yaw: bool,
) -> Result<GoalRequest, crate::pipeline::ingest::IngestError> {
    use crate::pipeline::ingest::{IngestError, IngestErrorKind};
    if msg.header.frame_id.is_empty() {
        return Err(IngestError::new(
            IngestErrorKind::Frame,
            "header.frame_id is empty: a goal needs a frame (map, odom, base_link, …)",
        ));
    }
    let pose = convoi_ros::convert::pose2(&msg.pose, "PoseStamped.pose")?;
    Ok(GoalRequest {
        origin: GoalOrigin::Topic,
        frame: msg.header.frame_id.clone(),
        pose,
        honour_yaw,
        route: Vec::new(),
    })
}
