//! # convoi-live
//!
//! Live data for convoi over the Foxglove WebSocket protocol, served by the
//! official [`foxglove`] SDK: ROS 2 messages as `cdr` with `ros2msg`
//! schemas (the same schema text rosbag2 writes into MCAP) and JSON with
//! JSON Schemas, so the Foxglove app shows the robot as it runs.
//!
//! [`LiveServer`] owns its own foxglove [`Context`](foxglove::Context) (its
//! channels are never shared with another server or with the SDK's global
//! context) and its own small tokio runtime, so it is started, fed and
//! stopped from plain threads. Publishing never waits on a viewer: see
//! [`LiveServer`] for what happens when one falls behind.
//!
//! The SDK negotiates the WebSocket subprotocols `foxglove.sdk.v1` and
//! `foxglove.sdk.v1.1` (what the Foxglove app offers); a client that offers
//! only the legacy `foxglove.websocket.v1` is refused at the handshake.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod channels;
pub mod error;
pub mod server;

pub use error::LiveError;
pub use server::LiveServer;
