//! The live view: the recorder's tap into the Foxglove WebSocket server, so
//! a viewer sees the channels a recording holds (camera, numbered image,
//! paths, `/tf`, decisions, status) as they happen — on the robot
//! (`[live] listen`) and in `convoi demo --live`. Publishing never waits on
//! a viewer (see [`convoi_live::LiveServer`]). A topic recorded as
//! transient-local ([`Qos::Latched`]: `/tf_static`, the goal, the reference
//! path, the marked image) is a latched channel: a viewer that subscribes
//! late gets its latest message, as from foxglove_bridge.

use convoi_bag::Tap;
use convoi_live::{LiveError, LiveOptions, LiveServer};
use convoi_ros::node::Qos;
use std::net::SocketAddr;
use std::sync::Arc;

/// The ROS distribution whose message definitions convoi speaks, for the
/// viewers (`serverInfo.metadata.ROS_DISTRO`, as foxglove_bridge sends it):
/// Foxglove and Lichtblick then treat the data as ROS 2 and their 3D
/// panel's "Publish pose" writes ROS 2 CDR.
pub const ROS_DISTRO: &str = "jazzy";

/// The server as the recorder's tap.
pub struct LiveTap(pub Arc<LiveServer>);

impl Tap for LiveTap {
    fn ros(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos: Qos,
        log_time: u64,
        cdr: &[u8],
    ) {
        if qos == Qos::Latched {
            self.0
                .publish_cdr_latched(topic, type_name, definition, log_time, cdr);
        } else {
            self.0
                .publish_cdr(topic, type_name, definition, log_time, cdr);
        }
    }

    fn json(&mut self, topic: &str, schema_name: &str, schema: &str, log_time: u64, json: &[u8]) {
        self.0
            .publish_json(topic, schema_name, schema, log_time, json);
    }
}

/// A live view called `name` that says it speaks [`ROS_DISTRO`]; no client
/// publishing.
pub fn options(name: &str) -> LiveOptions {
    LiveOptions {
        metadata: [("ROS_DISTRO".to_string(), ROS_DISTRO.to_string())].into(),
        ..LiveOptions::named(name)
    }
}

/// Starts the live view on `addr`, saying where to connect.
pub fn start(addr: SocketAddr, options: LiveOptions) -> Result<Arc<LiveServer>, LiveError> {
    let goals: Vec<&str> = options
        .client_topics
        .iter()
        .map(|t| t.topic.as_str())
        .collect();
    let server = LiveServer::start_with(addr, options.clone())?;
    let bound = server.local_addr();
    if bound.ip().is_loopback() {
        tracing::info!(
            "live view: open Foxglove, \"Open connection\", ws://{bound} (Foxglove WebSocket)"
        );
    } else {
        tracing::warn!(
            "live view on ws://{bound}: not loopback — whoever reaches this address sees the camera and the decisions"
        );
    }
    if !goals.is_empty() {
        let goals = goals.join(", ");
        if bound.ip().is_loopback() {
            tracing::info!(
                "live view: viewers may send goals on {goals} (live.accept_goals; the 3D panel's \"Publish pose\", its topic set to {goals})"
            );
        } else {
            tracing::warn!(
                "live view: viewers may send goals on {goals}, and the view is not on loopback: whoever reaches ws://{bound} can send the robot anywhere (live.accept_goals_beyond_loopback)"
            );
        }
    }
    Ok(Arc::new(server))
}
