//! # convoi-live
//!
//! Live data for convoi over the Foxglove WebSocket protocol v1: ROS 2
//! messages as `cdr` with `ros2msg` schemas (the same schema text rosbag2
//! writes into MCAP) and JSON with JSON Schemas, so the Foxglove app shows
//! the robot as it runs.
//!
//! The server is this crate's own (tokio and tokio-tungstenite, plain
//! `ws://`), not the `foxglove` SDK's: the SDK bounds each viewer's queue in
//! messages, not bytes (1024 camera frames of 2.7 MB is 2.8 GB per stalled
//! viewer), counts no drops per viewer, accepts any number of connections,
//! and serves only its own subprotocols. Here each viewer's queue is bounded
//! in bytes ([`VIEWER_QUEUE_BYTES`]), drops its oldest messages and counts
//! them ([`LiveServer::viewers`]), and at most [`MAX_VIEWERS`] viewers are
//! served. See [`LiveServer`] for what happens when one falls behind.
//!
//! [`LiveServer`] owns its channels (never shared with another server) and
//! its own small tokio runtime, so it is started, fed and stopped from
//! plain threads. Publishing never waits on a viewer.
//!
//! The WebSocket subprotocols accepted are `foxglove.sdk.v1` (what the
//! Foxglove app offers; chosen when offered) and the legacy
//! `foxglove.websocket.v1` (Lichtblick, `@foxglove/ws-protocol`'s
//! `FoxgloveClient`): the same wire format, schemas inline in `advertise`.
//! A client offering neither is refused at the handshake (HTTP 400).
//! Viewers subscribe and receive `Message Data`; a latched channel
//! ([`LiveServer::publish_cdr_latched`]) sends its latest message to each
//! new subscriber. The one optional capability is `clientPublish`, off
//! unless [`LiveOptions::client_topics`] names topics: then a client may
//! advertise a `cdr` channel on one of them and publish, and each message
//! goes to [`LiveServer::on_client_message`]'s handler. Other requests
//! (parameters, services, …) are answered with a `status` error.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod channels;
mod client_publish;
mod connection;
pub mod error;
mod options;
mod protocol;
mod queue;
pub mod server;
mod shared;
mod viewer;

pub use client_publish::{ClientMessage, ViewerReply};
pub use error::LiveError;
pub use options::{ClientTopic, LiveOptions};
pub use protocol::{SUBPROTOCOL_SDK_V1, SUBPROTOCOL_WEBSOCKET_V1};
pub use server::{LiveServer, MAX_VIEWERS};
pub use viewer::{VIEWER_CONTROL_MESSAGES, VIEWER_QUEUE_BYTES, ViewerStats};
