//! One connected viewer: its two outgoing queues (protocol messages, bounded
//! in count; message data, bounded in bytes), what it subscribed to, and
//! what it was sent and lost.

use std::collections::{HashMap, VecDeque};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};

use tokio::sync::Notify;

use crate::queue::{ByteQueue, Queued};

/// Bytes of message data queued per viewer, at most (frames as sent:
/// payload plus 13 bytes of header). A newer message that does not fit
/// pushes out the oldest; a message larger than this alone is dropped for
/// the viewer. 32 MiB: about 11 raw 720p RGB frames, or 300 JPEG frames of
/// 100 kB. Payloads are shared between viewers (counted in full for each),
/// so stalled viewers hold at most this much each; beyond it a viewer holds
/// only the one frame being written and what its socket's buffers take.
pub const VIEWER_QUEUE_BYTES: usize = 32 * 1024 * 1024;

/// Protocol messages (`advertise`, `status`, …) queued per viewer, at most.
/// A viewer that lets this many pile up (it does not read and keeps sending
/// bad requests, or new topics keep appearing) is disconnected.
pub const VIEWER_CONTROL_MESSAGES: usize = 256;

/// What one viewer is doing, as [`LiveServer::viewers`](crate::LiveServer::viewers) reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewerStats {
    /// The server's number for the connection (1, 2, … in order of arrival).
    pub id: u64,
    /// Where it connects from.
    pub peer: SocketAddr,
    /// The subprotocol negotiated.
    pub subprotocol: &'static str,
    /// Its subscriptions now.
    pub subscriptions: usize,
    /// Messages waiting to be written to it.
    pub queued_messages: usize,
    /// Their bytes (payload plus header, counted per viewer).
    pub queued_bytes: usize,
    /// The most bytes that ever waited for it (never above [`VIEWER_QUEUE_BYTES`]).
    pub peak_queued_bytes: usize,
    /// Messages handed to its socket.
    pub sent_messages: u64,
    /// Messages it lost: the oldest, pushed out when its queue was full, and
    /// any message larger than [`VIEWER_QUEUE_BYTES`].
    pub dropped_messages: u64,
    /// Their bytes.
    pub dropped_bytes: u64,
}

/// What the writer task sends next.
#[derive(Debug)]
pub(crate) enum Outgoing {
    /// A JSON text frame.
    Text(String),
    /// A `Message Data` frame.
    Data(Queued),
}

/// A connected viewer, shared by its connection task and the channels it
/// subscribed to.
#[derive(Debug)]
pub(crate) struct Viewer {
    pub id: u64,
    pub peer: SocketAddr,
    pub subprotocol: &'static str,
    control: Mutex<VecDeque<String>>,
    data: Mutex<ByteQueue>,
    /// Subscription id → channel id.
    subscriptions: Mutex<HashMap<u32, u64>>,
    /// Woken when something is queued (one permit is kept if nobody waits).
    wake: Notify,
    /// Set when the control queue overflowed: the connection is cut.
    kicked: AtomicBool,
    kick: Notify,
}

fn locked<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Viewer {
    pub fn new(id: u64, peer: SocketAddr, subprotocol: &'static str) -> Self {
        Self::with_budget(id, peer, subprotocol, VIEWER_QUEUE_BYTES)
    }

    fn with_budget(id: u64, peer: SocketAddr, subprotocol: &'static str, budget: usize) -> Self {
        Viewer {
            id,
            peer,
            subprotocol,
            control: Mutex::new(VecDeque::new()),
            data: Mutex::new(ByteQueue::new(budget)),
            subscriptions: Mutex::new(HashMap::new()),
            wake: Notify::new(),
            kicked: AtomicBool::new(false),
            kick: Notify::new(),
        }
    }

    /// Queues a protocol message; on overflow the viewer is kicked instead.
    pub fn send_control(&self, text: String) {
        let mut control = locked(&self.control);
        if control.len() >= VIEWER_CONTROL_MESSAGES {
            drop(control);
            if !self.kicked.swap(true, Ordering::AcqRel) {
                self.kick.notify_one();
            }
            return;
        }
        control.push_back(text);
        drop(control);
        self.wake.notify_one();
    }

    /// Queues message data (dropping the oldest to stay within the budget).
    /// Does no I/O and never waits on the viewer.
    pub fn send_data(&self, message: Queued) {
        let queued = locked(&self.data).push(message);
        if queued {
            self.wake.notify_one();
        }
    }

    /// The next thing to send, protocol messages first; waits until there is one.
    pub async fn next_outgoing(&self) -> Outgoing {
        loop {
            if let Some(text) = locked(&self.control).pop_front() {
                return Outgoing::Text(text);
            }
            if let Some(message) = locked(&self.data).pop() {
                return Outgoing::Data(message);
            }
            self.wake.notified().await;
        }
    }

    /// Resolves once the viewer was kicked (its control queue overflowed).
    pub async fn kicked(&self) {
        while !self.kicked.load(Ordering::Acquire) {
            self.kick.notified().await;
        }
    }

    /// Records a subscription; `false` if the id is already in use or the
    /// channel already subscribed (one subscription per channel).
    pub fn add_subscription(&self, subscription_id: u32, channel_id: u64) -> bool {
        let mut subs = locked(&self.subscriptions);
        if subs.contains_key(&subscription_id) || subs.values().any(|&c| c == channel_id) {
            return false;
        }
        subs.insert(subscription_id, channel_id);
        true
    }

    /// The channel of a subscription.
    pub fn channel_of(&self, subscription_id: u32) -> Option<u64> {
        locked(&self.subscriptions).get(&subscription_id).copied()
    }

    /// Forgets a subscription and its queued messages, returning its channel.
    /// (Call after the channel no longer queues for it.)
    pub fn remove_subscription(&self, subscription_id: u32) -> Option<u64> {
        let channel = locked(&self.subscriptions).remove(&subscription_id)?;
        locked(&self.data).forget_subscription(subscription_id);
        Some(channel)
    }

    /// Every subscription, emptied (the viewer went), and its queues freed.
    pub fn take_subscriptions(&self) -> Vec<(u32, u64)> {
        locked(&self.data).clear();
        locked(&self.control).clear();
        locked(&self.subscriptions).drain().collect()
    }

    /// What this viewer is doing now.
    pub fn stats(&self) -> ViewerStats {
        let subscriptions = locked(&self.subscriptions).len();
        let data = locked(&self.data);
        let counts = data.counts();
        ViewerStats {
            id: self.id,
            peer: self.peer,
            subprotocol: self.subprotocol,
            subscriptions,
            queued_messages: data.len(),
            queued_bytes: data.bytes(),
            peak_queued_bytes: counts.peak_bytes,
            sent_messages: counts.taken,
            dropped_messages: counts.dropped_messages,
            dropped_bytes: counts.dropped_bytes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytes::Bytes;

    fn viewer(budget: usize) -> Viewer {
        Viewer::with_budget(1, SocketAddr::from(([127, 0, 0, 1], 1)), "x", budget)
    }

    #[test]
    fn control_messages_go_first_and_an_overflow_kicks() {
        let v = viewer(1000);
        v.send_data(Queued {
            subscription_id: 1,
            log_time: 5,
            payload: Bytes::from_static(b"abc"),
        });
        v.send_control("advertise".into());
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .expect("runtime");
        rt.block_on(async {
            assert!(matches!(v.next_outgoing().await, Outgoing::Text(t) if t == "advertise"));
            assert!(matches!(v.next_outgoing().await, Outgoing::Data(d) if d.log_time == 5));
        });
        for _ in 0..=VIEWER_CONTROL_MESSAGES {
            v.send_control("status".into());
        }
        rt.block_on(async {
            tokio::time::timeout(std::time::Duration::from_secs(1), v.kicked())
                .await
                .expect("kicked");
        });
        assert_eq!(v.stats().sent_messages, 1);
    }

    #[test]
    fn one_subscription_per_id_and_per_channel() {
        let v = viewer(1000);
        assert!(v.add_subscription(1, 10));
        assert!(!v.add_subscription(1, 11), "id in use");
        assert!(!v.add_subscription(2, 10), "channel already subscribed");
        assert_eq!(v.remove_subscription(1), Some(10));
        assert!(v.add_subscription(2, 10));
        assert_eq!(v.take_subscriptions(), vec![(2, 10)]);
        assert_eq!(v.stats().subscriptions, 0);
    }
}
