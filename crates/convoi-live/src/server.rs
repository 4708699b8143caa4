//! The live server: a Foxglove WebSocket server with its own context and runtime.

use std::net::SocketAddr;
use std::sync::mpsc;
use std::time::Duration;

use foxglove::{Context, PartialMetadata, WebSocketServer, WebSocketServerHandle};

use crate::channels::{ChannelSpec, ChannelTable};
use crate::error::LiveError;

/// Messages queued per client before the oldest are dropped (the SDK's
/// default, set here so that this crate's documentation stays true).
pub const CLIENT_BACKLOG_MESSAGES: usize = 1024;

/// How long [`LiveServer::stop`] waits for clients to be sent their close
/// frame before their tasks are aborted (a stalled client never takes it).
const STOP_GRACE: Duration = Duration::from_secs(2);

/// A Foxglove WebSocket server for live data (plain `ws://`, no TLS).
///
/// Channels are created on a topic's first publish and advertised to every
/// client; a client receives a topic's messages once it subscribes to it.
///
/// ### A slow or vanished viewer never slows the caller
///
/// Publishing does no I/O. For each client subscribed to the topic the SDK
/// copies the message into that client's own bounded queue of
/// [`CLIENT_BACKLOG_MESSAGES`] messages with a non-blocking `try_send`, and a
/// task on the server's runtime writes the queue to the socket. When a
/// client's queue is full (it reads slower than we publish, or its TCP
/// connection stalled), the SDK drops that client's *oldest* queued messages
/// to make room for the new one (up to 10 per publish; should the queue
/// still be full, the new message is dropped for that client). The client
/// therefore sees a gap and then the newest data; other clients and the
/// caller are unaffected. The SDK logs `outbox for client … full` at info
/// level, at most once every 30 s. (foxglove 0.30.3,
/// `src/websocket/connected_client/send_lossy.rs` `send_lossy`, called from
/// `ConnectedClient::log` in `src/websocket/connected_client.rs`.)
///
/// Protocol messages (`serverInfo`, `advertise`, status) use a second queue
/// of the same size; if that one fills, the SDK disconnects the client
/// rather than block. A stalled client holds at most
/// [`CLIENT_BACKLOG_MESSAGES`] messages of memory (for 100 kB messages,
/// about 100 MB) until it reads or goes.
///
/// Publishing on a topic no client subscribes to costs a read lock, a hash
/// look-up, two string compares and an atomic load: the payload is not
/// touched or copied.
pub struct LiveServer {
    /// The SDK's handle; `None` once stopped.
    handle: Option<WebSocketServerHandle>,
    /// The runtime the server's tasks run on; `None` once stopped.
    runtime: Option<tokio::runtime::Runtime>,
    channels: ChannelTable,
    local_addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("local_addr", &self.local_addr)
            .field("topics", &self.channels.len())
            .field("clients", &self.clients())
            .finish()
    }
}

impl LiveServer {
    /// Starts the server on `addr` (e.g. 127.0.0.1:8765; port 0 = pick one). `name` is shown in Foxglove.
    ///
    /// The server runs on a one-worker tokio runtime of its own, so this may be
    /// called from any thread, inside an async runtime too (it then blocks
    /// that thread for the bind).
    pub fn start(addr: SocketAddr, name: &str) -> Result<LiveServer, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("convoi-live")
            .enable_all()
            .build()
            .map_err(LiveError::Runtime)?;
        let context = Context::new();
        // The SDK formats "{host}:{port}", so an IPv6 host needs its brackets.
        let host = match addr {
            SocketAddr::V4(v4) => v4.ip().to_string(),
            SocketAddr::V6(v6) => format!("[{}]", v6.ip()),
        };
        let builder = WebSocketServer::new()
            .name(name)
            .bind(host, addr.port())
            .message_backlog_size(CLIENT_BACKLOG_MESSAGES)
            .context(&context);
        // Started inside our runtime, the SDK puts its tasks on it.
        let (tx, rx) = mpsc::sync_channel(1);
        runtime.spawn(async move {
            // The receiver only goes if start gave up; nothing to tell then.
            let _ = tx.send(builder.start().await);
        });
        let handle = rx
            .recv()
            .map_err(|_| LiveError::StartAborted(addr))?
            .map_err(|source| LiveError::Start { addr, source })?;
        let local_addr = SocketAddr::new(addr.ip(), handle.port());
        tracing::info!(%local_addr, name, "live: Foxglove WebSocket server started");
        Ok(LiveServer {
            handle: Some(handle),
            runtime: Some(runtime),
            channels: ChannelTable::new(context),
            local_addr,
        })
    }

    /// The address actually bound (for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Publishes a ROS 2 message already CDR-encoded (with the 4-byte encapsulation header), on `topic`
    /// with message encoding "cdr", schema `type_name` (like "sensor_msgs/msg/LaserScan") with schema encoding "ros2msg"
    /// and schema data `definition` (the ros2msg text, the same text rosbag2 writes into MCAP). Channel is created on first use of a topic.
    ///
    /// Never blocks on clients (see [`LiveServer`]). The first publish on a
    /// topic fixes its encoding, type and definition; a later publish on the
    /// same topic with another encoding or type name is dropped, with one
    /// warning per topic.
    pub fn publish_cdr(
        &self,
        topic: &str,
        type_name: &str,
        definition: &str,
        log_time_ns: u64,
        cdr: &[u8],
    ) {
        let spec = ChannelSpec {
            message_encoding: "cdr",
            schema_name: type_name,
            schema_encoding: "ros2msg",
            schema_data: definition,
        };
        self.publish(topic, spec, log_time_ns, cdr);
    }

    /// Publishes JSON on `topic` with message encoding "json" and a JSON Schema (schema encoding "jsonschema").
    ///
    /// `schema_name` names the schema in Foxglove and `json_schema` is its
    /// text. The bytes are sent as given (not validated). Never blocks on
    /// clients (see [`LiveServer`]); the first publish on a topic fixes its
    /// encoding and schema, as for [`LiveServer::publish_cdr`].
    pub fn publish_json(
        &self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
        log_time_ns: u64,
        json: &[u8],
    ) {
        let spec = ChannelSpec {
            message_encoding: "json",
            schema_name,
            schema_encoding: "jsonschema",
            schema_data: json_schema,
        };
        self.publish(topic, spec, log_time_ns, json);
    }

    /// Logs `payload` on the topic's channel, which hands it to each
    /// subscribed client's queue (or does nothing if none is subscribed).
    fn publish(&self, topic: &str, spec: ChannelSpec<'_>, log_time_ns: u64, payload: &[u8]) {
        if let Some(channel) = self.channels.get_or_create(topic, spec) {
            channel.log_with_meta(
                payload,
                PartialMetadata {
                    log_time: Some(log_time_ns),
                },
            );
        }
    }

    /// Number of connected clients.
    pub fn clients(&self) -> usize {
        self.handle
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    /// Stops the server.
    ///
    /// Clients are sent a close frame; those that do not take it within two
    /// seconds (a stalled client) are cut off. Dropping a [`LiveServer`] stops
    /// it the same way.
    pub fn stop(mut self) {
        self.shutdown();
    }

    /// Stops the SDK server, then the runtime. Idempotent.
    fn shutdown(&mut self) {
        let (Some(handle), Some(runtime)) = (self.handle.take(), self.runtime.take()) else {
            return;
        };
        let shutdown = handle.stop();
        let (tx, rx) = mpsc::sync_channel(1);
        runtime.spawn(async move {
            // Timing out drops the SDK's shutdown handle, which aborts the client tasks.
            let graceful = tokio::time::timeout(STOP_GRACE, shutdown.wait())
                .await
                .is_ok();
            let _ = tx.send(graceful);
        });
        match rx.recv_timeout(STOP_GRACE + Duration::from_secs(1)) {
            Ok(true) => {}
            Ok(false) | Err(_) => tracing::warn!(
                local_addr = %self.local_addr,
                "live: clients did not close in time; their connections were cut"
            ),
        }
        runtime.shutdown_timeout(Duration::from_secs(1));
        tracing::info!(local_addr = %self.local_addr, "live: Foxglove WebSocket server stopped");
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

// A server is shared between the threads that publish.
const _: fn() = || {
    fn shared<T: Send + Sync>() {}
    shared::<LiveServer>();
};
