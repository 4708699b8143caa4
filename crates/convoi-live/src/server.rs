//! The live server: a Foxglove WebSocket server with its own runtime.

use std::net::SocketAddr;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::watch;

use crate::channels::ChannelSpec;
use crate::client_publish::ClientMessage;
use crate::connection;
use crate::error::LiveError;
use crate::options::LiveOptions;
use crate::shared::Shared;
use crate::viewer::ViewerStats;

/// Viewers served at once. Connection number `MAX_VIEWERS + 1` completes its
/// handshake, is sent a `status` error saying why and a close frame (code
/// 1013, "try again later"), and is counted in
/// [`LiveServer::refused_connections`]; the slot frees when a viewer leaves.
/// With [`VIEWER_QUEUE_BYTES`](crate::VIEWER_QUEUE_BYTES) each, stalled
/// viewers hold at most 16 × 32 MiB = 512 MiB of message data.
pub const MAX_VIEWERS: usize = 16;

/// How long [`LiveServer::stop`] waits for clients to take their close
/// frame before their connections are cut (a stalled client never takes it).
const STOP_GRACE: Duration = Duration::from_secs(2);

/// How often a viewer that keeps losing messages is logged, at most.
const DROP_LOG_INTERVAL: Duration = Duration::from_secs(10);

/// A Foxglove WebSocket server for live data (plain `ws://`, no TLS).
///
/// Channels are created on a topic's first publish and advertised to every
/// viewer; a viewer receives a topic's messages once it subscribes to it.
/// A *latched* channel ([`LiveServer::publish_cdr_latched`]) keeps its
/// latest message and sends it to each viewer right after it subscribes, as
/// foxglove_bridge does for transient-local ROS topics (`/tf_static`, a
/// goal): a viewer that comes late still gets it.
///
/// Clients publish only where [`LiveOptions::client_topics`] allows (off by
/// default), to the handler set with [`LiveServer::on_client_message`].
///
/// ### A slow or vanished viewer never slows the caller
///
/// Publishing does no I/O and never waits on a viewer. A topic nobody
/// subscribes to costs a read lock, a hash look-up, two string compares and
/// a second read lock: the payload is not touched. Otherwise the payload is
/// copied once into a shared buffer, and each subscribed viewer's queue gets
/// a reference to it; a task per viewer on the server's runtime writes that
/// queue to the socket.
///
/// Each viewer's queue holds at most
/// [`VIEWER_QUEUE_BYTES`](crate::VIEWER_QUEUE_BYTES) (32 MiB) of message
/// data, counted as the frames it will send. When a new message does not
/// fit (the viewer reads slower than we publish, or its TCP connection
/// stalled), that viewer's *oldest* messages are dropped to make room; a
/// message larger than the whole budget is dropped for it. The viewer sees a
/// gap, then the newest data; other viewers and the caller are unaffected.
/// [`LiveServer::viewers`] counts each viewer's drops (messages and bytes),
/// and a warning names a viewer that drops, at most every 10 s.
///
/// Protocol messages (`serverInfo`, `advertise`, `status`) have a queue of
/// their own of [`VIEWER_CONTROL_MESSAGES`](crate::VIEWER_CONTROL_MESSAGES);
/// a viewer that lets it fill is disconnected rather than waited for. At
/// most [`MAX_VIEWERS`] viewers are served at once.
pub struct LiveServer {
    shared: Arc<Shared>,
    /// Tells the tasks to stop; `None` once stopped.
    stop: Option<watch::Sender<bool>>,
    /// Says when the accept loop has closed every connection and the listener.
    accept_done: Option<Mutex<mpsc::Receiver<()>>>,
    /// The runtime the server's tasks run on; `None` once stopped.
    runtime: Option<tokio::runtime::Runtime>,
    local_addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("local_addr", &self.local_addr)
            .field("topics", &self.shared.channels.len())
            .field("clients", &self.clients())
            .finish()
    }
}

impl LiveServer {
    /// Starts the server on `addr` (e.g. 127.0.0.1:8765; port 0 = pick one). `name` is shown in Foxglove.
    ///
    /// The server runs on a one-worker tokio runtime of its own, so this may be
    /// called from any thread, inside an async runtime too. No metadata, no
    /// client publishing: see [`LiveServer::start_with`].
    pub fn start(addr: SocketAddr, name: &str) -> Result<LiveServer, LiveError> {
        Self::start_with(addr, LiveOptions::named(name))
    }

    /// Starts the server on `addr` as `options` say (name, `serverInfo`
    /// metadata, the topics clients may publish on).
    pub fn start_with(addr: SocketAddr, options: LiveOptions) -> Result<LiveServer, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("convoi-live")
            .enable_all()
            .build()
            .map_err(LiveError::Runtime)?;
        let start_error = |source| LiveError::Start { addr, source };
        let std_listener = std::net::TcpListener::bind(addr).map_err(start_error)?;
        std_listener.set_nonblocking(true).map_err(start_error)?;
        let local_addr = std_listener.local_addr().map_err(start_error)?;
        let listener = {
            let _entered = runtime.enter();
            tokio::net::TcpListener::from_std(std_listener).map_err(start_error)?
        };
        let session_id = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_millis())
            .to_string();
        let name = options.name.clone();
        let shared = Arc::new(Shared::new(options, session_id));
        let (stop, stopped) = watch::channel(false);
        let (done_tx, done_rx) = mpsc::sync_channel(1);
        runtime.spawn(connection::reporter(
            shared.clone(),
            stopped.clone(),
            DROP_LOG_INTERVAL,
        ));
        runtime.spawn({
            let shared = shared.clone();
            async move {
                connection::accept_loop(listener, shared, stopped, STOP_GRACE).await;
                let _ = done_tx.send(());
            }
        });
        tracing::info!(%local_addr, %name, "live: Foxglove WebSocket server started");
        Ok(LiveServer {
            shared,
            stop: Some(stop),
            accept_done: Some(Mutex::new(done_rx)),
            runtime: Some(runtime),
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
        self.shared.publish(
            topic,
            ros2_spec(type_name, definition, false),
            log_time_ns,
            cdr,
        );
    }

    /// Publishes like [`LiveServer::publish_cdr`] on a *latched* channel:
    /// the channel keeps this message (the latest replaces the one before)
    /// and sends it to every viewer that subscribes later, right after its
    /// subscribe — what a transient-local ROS topic gives a late subscriber.
    /// One message is kept per topic. The first publish on a topic decides
    /// whether its channel is latched.
    pub fn publish_cdr_latched(
        &self,
        topic: &str,
        type_name: &str,
        definition: &str,
        log_time_ns: u64,
        cdr: &[u8],
    ) {
        self.shared.publish(
            topic,
            ros2_spec(type_name, definition, true),
            log_time_ns,
            cdr,
        );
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
            latched: false,
        };
        self.shared.publish(topic, spec, log_time_ns, json);
    }

    /// Sets who takes the messages clients publish on
    /// [`LiveOptions::client_topics`] (replacing any handler before). Until
    /// one is set, such messages are refused with a `status` error saying
    /// the server does not take them yet.
    ///
    /// `handler` is called on the server's runtime, once per message, in the
    /// order each viewer sent them: it must return quickly and never block
    /// (hand the message on, e.g. with a `try_send`). A panic in it is
    /// caught: the viewer is sent a `status` error, the connection stays.
    pub fn on_client_message(&self, handler: impl Fn(ClientMessage) + Send + Sync + 'static) {
        self.shared
            .set_client_handler(crate::client_publish::ClientHandler(Arc::new(handler)));
    }

    /// Number of connected viewers (at most [`MAX_VIEWERS`]).
    pub fn clients(&self) -> usize {
        self.shared.viewer_count()
    }

    /// Each connected viewer's queue, sends and drops, in order of arrival.
    pub fn viewers(&self) -> Vec<ViewerStats> {
        self.shared.viewer_stats()
    }

    /// Connections turned away so far: over [`MAX_VIEWERS`], or more
    /// connections open at once than twice that (handshakes included).
    pub fn refused_connections(&self) -> u64 {
        self.shared.refused_count()
    }

    /// Stops the server.
    ///
    /// Clients are sent a close frame; those that do not take it within two
    /// seconds (a stalled client) are cut off. The port is free when this
    /// returns. Dropping a [`LiveServer`] stops it the same way.
    pub fn stop(mut self) {
        self.shutdown();
    }

    /// Stops the tasks, then the runtime. Idempotent.
    fn shutdown(&mut self) {
        let (Some(stop), Some(runtime)) = (self.stop.take(), self.runtime.take()) else {
            return;
        };
        let _ = stop.send(true);
        if let Some(done) = self.accept_done.take()
            && done
                .into_inner()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .recv_timeout(STOP_GRACE + Duration::from_secs(2))
                .is_err()
        {
            tracing::warn!(local_addr = %self.local_addr, "live: the server's tasks did not end in time");
        }
        // Drops whatever is left, the listener included.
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

/// The channel of a ROS 2 message type: CDR messages, `ros2msg` schema.
fn ros2_spec<'a>(type_name: &'a str, definition: &'a str, latched: bool) -> ChannelSpec<'a> {
    ChannelSpec {
        message_encoding: "cdr",
        schema_name: type_name,
        schema_encoding: "ros2msg",
        schema_data: definition,
        latched,
    }
}
