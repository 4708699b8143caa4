//! The live view: the recorder's tap into the Foxglove WebSocket server, so
//! a viewer sees the channels a recording holds (camera, numbered image,
//! paths, `/tf`, decisions, status) as they happen — on the robot
//! (`[live] listen`) and in `convoi demo --live`. Publishing never waits on
//! a viewer (see [`convoi_live::LiveServer`]).

use convoi_bag::Tap;
use convoi_live::{LiveError, LiveServer};
use std::net::SocketAddr;
use std::sync::Arc;

/// The server as the recorder's tap.
pub struct LiveTap(pub Arc<LiveServer>);

impl Tap for LiveTap {
    fn ros(&mut self, topic: &str, type_name: &str, definition: &str, log_time: u64, cdr: &[u8]) {
        self.0
            .publish_cdr(topic, type_name, definition, log_time, cdr);
    }

    fn json(&mut self, topic: &str, schema_name: &str, schema: &str, log_time: u64, json: &[u8]) {
        self.0
            .publish_json(topic, schema_name, schema, log_time, json);
    }
}

/// Starts the live view on `addr`, saying where to connect.
pub fn start(addr: SocketAddr, name: &str) -> Result<Arc<LiveServer>, LiveError> {
    let server = LiveServer::start(addr, name)?;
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
    Ok(Arc::new(server))
}
