//! What the server's tasks and its publishers share: the channels, the
//! viewers (at most [`MAX_VIEWERS`](crate::MAX_VIEWERS)), the counts, and
//! who takes client messages.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, RwLock};
use std::time::{Duration, Instant};

use bytes::Bytes;

use crate::channels::{ChannelSpec, ChannelTable};
use crate::client_publish::ClientHandler;
use crate::options::LiveOptions;
use crate::protocol;
use crate::viewer::{Viewer, ViewerStats};

/// Refused connections and accept errors are logged at most this often.
const LOG_INTERVAL: Duration = Duration::from_secs(10);

/// Lets a log line through at most once per [`LOG_INTERVAL`], counting the
/// ones held back.
#[derive(Debug, Default)]
struct RateLimit {
    last: Option<Instant>,
    held_back: u64,
}

impl RateLimit {
    /// `Some(lines held back since the last one)` when this one may be logged.
    fn allow(&mut self) -> Option<u64> {
        let now = Instant::now();
        if self
            .last
            .is_some_and(|last| now.duration_since(last) < LOG_INTERVAL)
        {
            self.held_back += 1;
            return None;
        }
        self.last = Some(now);
        Some(std::mem::take(&mut self.held_back))
    }
}

/// A connection after its handshake: a viewer, or one too many.
#[derive(Debug)]
pub(crate) enum Registered {
    Viewer(Arc<Viewer>),
    Full,
}

/// The state of one server.
#[derive(Debug)]
pub(crate) struct Shared {
    /// Name, metadata and the topics clients may publish on.
    pub options: LiveOptions,
    session_id: String,
    pub channels: ChannelTable,
    /// Takes client messages; `None` until set (they are refused meanwhile).
    client_handler: RwLock<Option<ClientHandler>>,
    viewers: Mutex<Vec<Arc<Viewer>>>,
    next_viewer_id: AtomicU64,
    refused: AtomicU64,
    refused_log: Mutex<RateLimit>,
    accept_log: Mutex<RateLimit>,
}

fn locked<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Shared {
    pub fn new(options: LiveOptions, session_id: String) -> Self {
        Shared {
            options,
            session_id,
            channels: ChannelTable::default(),
            client_handler: RwLock::new(None),
            viewers: Mutex::new(Vec::new()),
            next_viewer_id: AtomicU64::new(1),
            refused: AtomicU64::new(0),
            refused_log: Mutex::new(RateLimit::default()),
            accept_log: Mutex::new(RateLimit::default()),
        }
    }

    /// Hands `payload` to every viewer subscribed to the topic's channel
    /// (created, and advertised to every viewer, on first use). One copy of
    /// the payload is shared by all of them; none when nobody subscribed and
    /// the channel is not latched (a latched one keeps it for later ones).
    pub fn publish(&self, topic: &str, spec: ChannelSpec<'_>, log_time: u64, payload: &[u8]) {
        let channel = self.channels.get_or_create(topic, spec, |created| {
            let advertise = protocol::advertise([created.info()]);
            for viewer in locked(&self.viewers).iter() {
                viewer.send_control(advertise.clone());
            }
        });
        let Some(channel) = channel else {
            return;
        };
        if !channel.is_latched() && !channel.has_subscribers() {
            return;
        }
        channel.publish(log_time, Bytes::copy_from_slice(payload));
    }

    /// Sets who takes client messages from now on.
    pub fn set_client_handler(&self, handler: ClientHandler) {
        *self
            .client_handler
            .write()
            .unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(handler);
    }

    /// Who takes client messages, if anyone yet.
    pub fn client_handler(&self) -> Option<ClientHandler> {
        self.client_handler
            .read()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .clone()
    }

    /// Registers a viewer that completed its handshake, queueing its
    /// `serverInfo` and the `advertise` of every channel; [`Registered::Full`]
    /// at [`MAX_VIEWERS`](crate::MAX_VIEWERS).
    pub fn register(&self, peer: SocketAddr, subprotocol: &'static str) -> Registered {
        // Under the channel table's lock: no channel is created meanwhile, so
        // the viewer is advertised each exactly once (here or on creation).
        self.channels.with_all(|channels| {
            let mut viewers = locked(&self.viewers);
            if viewers.len() >= crate::MAX_VIEWERS {
                return Registered::Full;
            }
            let id = self.next_viewer_id.fetch_add(1, Ordering::Relaxed);
            let viewer = Arc::new(Viewer::new(id, peer, subprotocol));
            viewer.send_control(protocol::server_info(
                &self.options.name,
                &self.session_id,
                &self.options.metadata,
                !self.options.client_topics.is_empty(),
            ));
            viewer.send_control(protocol::advertise(channels.iter().map(|c| c.info())));
            viewers.push(viewer.clone());
            tracing::info!(
                viewer = id,
                %peer,
                subprotocol,
                viewers = viewers.len(),
                "live: viewer connected"
            );
            Registered::Viewer(viewer)
        })
    }

    /// Forgets a viewer that went: its subscriptions, queues and slot.
    pub fn unregister(&self, viewer: &Arc<Viewer>, why: &str) {
        // Not under the viewers' lock: the channel table's lock comes first.
        for (subscription_id, channel_id) in viewer.take_subscriptions() {
            if let Some(channel) = self.channels.by_id(channel_id) {
                channel.unsubscribe(viewer.id, subscription_id);
            }
        }
        let stats = viewer.stats();
        let left = {
            let mut viewers = locked(&self.viewers);
            viewers.retain(|v| v.id != viewer.id);
            viewers.len()
        };
        tracing::info!(
            viewer = viewer.id,
            peer = %viewer.peer,
            sent_messages = stats.sent_messages,
            dropped_messages = stats.dropped_messages,
            dropped_bytes = stats.dropped_bytes,
            viewers = left,
            "live: viewer left: {why}"
        );
    }

    /// Counts (and logs, rate-limited) a connection that was turned away.
    pub fn refused(&self, peer: SocketAddr, why: &str) {
        let total = self.refused.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(held_back) = locked(&self.refused_log).allow() {
            tracing::warn!(
                %peer,
                refused_total = total,
                not_logged_since_last = held_back,
                max_viewers = crate::MAX_VIEWERS,
                "live: connection refused: {why} (logged at most every {}s)",
                LOG_INTERVAL.as_secs()
            );
        }
    }

    /// Logs (rate-limited) a failed `accept`.
    pub fn accept_failed(&self, e: &std::io::Error) {
        if let Some(held_back) = locked(&self.accept_log).allow() {
            tracing::warn!(error = %e, not_logged_since_last = held_back, "live: accept failed");
        }
    }

    /// Connections refused so far.
    pub fn refused_count(&self) -> u64 {
        self.refused.load(Ordering::Relaxed)
    }

    /// Viewers connected now.
    pub fn viewer_count(&self) -> usize {
        locked(&self.viewers).len()
    }

    /// Each viewer's state, in order of arrival.
    pub fn viewer_stats(&self) -> Vec<ViewerStats> {
        let viewers: Vec<Arc<Viewer>> = locked(&self.viewers).clone();
        viewers.iter().map(|v| v.stats()).collect()
    }
}
