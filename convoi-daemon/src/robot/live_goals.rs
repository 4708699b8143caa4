//! Goals from the live view (`live.accept_goals`): a viewer's 3D panel
//! publishes a `geometry_msgs/PoseStamped` on the goal topic ("Publish
//! pose"), and it goes where a goal on the goal topic from DDS goes — the
//! same decoding (CDR, convoi-msgs), the same conversion and checks
//! ([`topic_goal`](super::goals::topic_goal)), the goal task (its frame
//! brought into odom through TF, refused if it cannot be), recorded on the
//! goal topic as received (and so latched for later viewers). The viewer is
//! told in `status` messages: accepted with its number, or refused and why,
//! and how it ended. Every other client publish is refused by the server.

use super::goals::{GoalCommand, topic_goal};
use super::inputs::{InputCounters, TopicGoals};
use super::log_once::RateLimit;
use crate::pipeline::goals::{Ended, GoalOrigin, Outcome};
use crate::pipeline::live_view;
use convoi_bag::RecorderHandle;
use convoi_core::config::PlatformConfig;
use convoi_live::{ClientMessage, ClientTopic, LiveOptions, LiveServer, ViewerReply};
use convoi_ros::msgs::PoseStamped;
use convoi_ros::node::{Qos, resolve_name};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;
use tokio::runtime::Handle;
use tokio::sync::oneshot;

/// The schema names a goal may be advertised with: the ROS 2 name, and the
/// short one Foxglove's and Lichtblick's 3D panel advertises.
const GOAL_SCHEMAS: [&str; 2] = ["geometry_msgs/msg/PoseStamped", "geometry_msgs/PoseStamped"];

/// The type name refusals use.
const GOAL_TYPE: &str = "geometry_msgs/msg/PoseStamped";

/// The live view `convoi run` serves: named after the node, saying it speaks
/// ROS 2, and with `live.accept_goals` taking goals on the goal topic (as
/// the node resolves it).
pub(super) fn live_options(platform: &PlatformConfig) -> LiveOptions {
    let mut options = live_view::options(&platform.ros.node_name);
    if platform.live.accept_goals {
        options.client_topics = vec![ClientTopic {
            topic: goal_topic(platform),
            schema_names: GOAL_SCHEMAS.map(String::from).to_vec(),
        }];
    } else {
        options.client_publish_hint =
            "convoi takes goals from the viewer only with live.accept_goals = true in its platform file".into();
    }
    options
}

/// The goal topic as the node resolves it.
fn goal_topic(platform: &PlatformConfig) -> String {
    resolve_name(&platform.ros.namespace, &platform.ros.goal_topic)
}

/// Sends the goals viewers publish to the goal task (`goals`), recording
/// each on the goal topic; the answers to the viewer wait on `rt`.
pub(super) fn accept(
    live: &LiveServer,
    platform: &PlatformConfig,
    goals: TopicGoals,
    recorder: Option<RecorderHandle>,
    counters: Arc<InputCounters>,
    rt: Handle,
) {
    let topic = goal_topic(platform);
    let refusals = RateLimit::new(Duration::from_secs(10));
    live.on_client_message(move |m| {
        let from = m.from.clone();
        match start(m, &topic, &goals, recorder.as_ref(), &rt) {
            Ok(()) => {
                counters.goals.fetch_add(1, Ordering::Relaxed);
            }
            Err(why) => {
                counters.dropped.fetch_add(1, Ordering::Relaxed);
                if let Some(held_back) = refusals.ready() {
                    tracing::warn!(
                        viewer = from.viewer,
                        peer = %from.peer,
                        not_logged_since_last = held_back,
                        "live view: goal refused: {why} (logged at most every 10 s)"
                    );
                }
                from.error(&format!("goal refused: {why}"));
            }
        }
    });
}

/// Decodes and checks the goal in `m` and hands it to the goal task; the
/// viewer hears on `rt` whether the task took it and how it ended.
fn start(
    m: ClientMessage,
    topic: &str,
    goals: &TopicGoals,
    recorder: Option<&RecorderHandle>,
    rt: &Handle,
) -> Result<(), String> {
    let msg: PoseStamped = convoi_ros::cdr::decode(&m.payload, GOAL_TYPE).map_err(|e| {
        convoi_core::quoted::cut(&format!("{GOAL_TYPE} does not decode: {e}")).into_owned()
    })?;
    // As received (before any check), as a goal from DDS is recorded.
    if let Some(r) = recorder {
        let t = super::ros_now().0.max(0) as u64;
        let stamp = convoi_ros::convert::stamp(&msg.header).map_or(t, |s| s.0.max(0) as u64);
        r.ros(topic, Qos::Latched, t, stamp, msg.clone());
    }
    let mut request = topic_goal(&msg, goals.honour_yaw).map_err(|e| e.message)?;
    request.origin = GoalOrigin::LiveView;
    let (pose, frame) = (request.pose, request.frame.clone());
    let (reply, replied) = oneshot::channel();
    let (ended, ends) = oneshot::channel();
    let sent = goals.handle.send(GoalCommand::Start {
        request,
        reply: Some(reply),
        ended: Some(ended),
    });
    if !sent {
        return Err("the goal task is busy with earlier goals".into());
    }
    let from = m.from;
    rt.spawn(async move {
        match replied.await {
            Ok(Ok(ticket)) => from.info(&format!(
                "goal {ticket} accepted: ({:.2}, {:.2}) heading {:.0}° in {}",
                pose.x,
                pose.y,
                pose.yaw.to_degrees(),
                convoi_core::quoted::cut(&frame)
            )),
            Ok(Err(why)) => return from.error(&format!("goal refused: {why}")),
            Err(_) => return,
        }
        // Until it ends (not when the same goal was in force already, or a
        // later goal asked to be followed instead).
        if let Ok(e) = ends.await {
            tell_ended(&from, &e);
        }
    });
    Ok(())
}

/// Tells the viewer how its goal ended.
fn tell_ended(to: &ViewerReply, e: &Ended) {
    let (n, t) = (e.ticket, e.elapsed_s);
    match &e.outcome {
        Outcome::Reached => to.info(&format!("goal {n} reached after {t:.1} s")),
        Outcome::Failed(why) => to.error(&format!("goal {n} aborted after {t:.1} s: {why}")),
        Outcome::Canceled => to.info(&format!("goal {n} canceled after {t:.1} s")),
        Outcome::Preempted => to.info(&format!(
            "goal {n} preempted by a newer goal after {t:.1} s"
        )),
    }
}
