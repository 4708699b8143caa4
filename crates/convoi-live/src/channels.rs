//! The server's channels, one per topic, created on a topic's first use,
//! who subscribed to each, and a latched channel's latest message.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, RwLock, RwLockReadGuard, RwLockWriteGuard};

use bytes::Bytes;

use crate::protocol::ChannelInfo;
use crate::queue::Queued;
use crate::viewer::Viewer;

/// What a topic carries: message encoding and schema. The first publish on a
/// topic decides it for the life of the server.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChannelSpec<'a> {
    /// Message encoding, e.g. `cdr` or `json`.
    pub message_encoding: &'static str,
    /// Schema name, e.g. `sensor_msgs/msg/LaserScan`.
    pub schema_name: &'a str,
    /// Schema encoding, e.g. `ros2msg` or `jsonschema`.
    pub schema_encoding: &'static str,
    /// Schema data (text for both encodings used here).
    pub schema_data: &'a str,
    /// Whether the channel keeps its latest message for each new subscriber.
    pub latched: bool,
}

/// A latched channel's latest message.
#[derive(Debug, Clone)]
struct Latest {
    log_time: u64,
    payload: Bytes,
}

/// A viewer's subscription to a channel.
#[derive(Debug, Clone)]
pub(crate) struct Subscriber {
    pub viewer: Arc<Viewer>,
    pub subscription_id: u32,
}

/// One topic's channel.
#[derive(Debug)]
pub(crate) struct Channel {
    /// Stable for the life of the server; never reused.
    pub id: u64,
    pub topic: String,
    pub message_encoding: &'static str,
    pub schema_name: String,
    pub schema_encoding: &'static str,
    pub schema: String,
    subscribers: RwLock<Vec<Subscriber>>,
    /// A latched channel's latest message (`None` on other channels). Held
    /// while a message is handed to the subscribers and while a viewer
    /// subscribes, so a new subscriber gets each message exactly once:
    /// through the latest, or handed out after it subscribed.
    latest: Option<Mutex<Option<Latest>>>,
    /// Set once a mismatched publish was reported, so the log is not flooded.
    mismatch_reported: AtomicBool,
}

fn read<T>(lock: &RwLock<T>) -> RwLockReadGuard<'_, T> {
    lock.read().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn write<T>(lock: &RwLock<T>) -> RwLockWriteGuard<'_, T> {
    lock.write()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn locked<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Channel {
    /// The channel as `advertise` describes it.
    pub fn info(&self) -> ChannelInfo<'_> {
        ChannelInfo {
            id: self.id,
            topic: &self.topic,
            encoding: self.message_encoding,
            schema_name: &self.schema_name,
            schema_encoding: self.schema_encoding,
            schema: &self.schema,
        }
    }

    /// Whether the channel keeps its latest message for new subscribers.
    pub fn is_latched(&self) -> bool {
        self.latest.is_some()
    }

    /// Hands `payload` to every subscriber (one shared copy), and on a
    /// latched channel keeps it as the latest for those that come later.
    pub fn publish(&self, log_time: u64, payload: Bytes) {
        let Some(latest) = &self.latest else {
            self.hand_out(log_time, &payload);
            return;
        };
        let mut latest = locked(latest);
        self.hand_out(log_time, &payload);
        *latest = Some(Latest { log_time, payload });
    }

    fn hand_out(&self, log_time: u64, payload: &Bytes) {
        for s in read(&self.subscribers).iter() {
            s.viewer.send_data(Queued {
                subscription_id: s.subscription_id,
                log_time,
                payload: payload.clone(),
            });
        }
    }

    /// Whether any viewer subscribed.
    pub fn has_subscribers(&self) -> bool {
        !read(&self.subscribers).is_empty()
    }

    /// Subscribes `viewer`; on a latched channel it is sent the latest
    /// message at once (as a transient-local ROS subscription gets it).
    pub fn subscribe(&self, viewer: Arc<Viewer>, subscription_id: u32) {
        let latest = self.latest.as_ref().map(locked);
        if let Some(Some(m)) = latest.as_deref() {
            viewer.send_data(Queued {
                subscription_id,
                log_time: m.log_time,
                payload: m.payload.clone(),
            });
        }
        write(&self.subscribers).push(Subscriber {
            viewer,
            subscription_id,
        });
        drop(latest);
    }

    pub fn unsubscribe(&self, viewer_id: u64, subscription_id: u32) {
        write(&self.subscribers)
            .retain(|s| !(s.viewer.id == viewer_id && s.subscription_id == subscription_id));
    }
}

#[derive(Debug, Default)]
struct Tables {
    by_topic: HashMap<String, Arc<Channel>>,
    by_id: HashMap<u64, Arc<Channel>>,
    next_id: u64,
}

/// The channels of one server, by topic and by id.
#[derive(Debug, Default)]
pub(crate) struct ChannelTable {
    tables: RwLock<Tables>,
}

impl ChannelTable {
    /// The number of topics that have a channel.
    pub fn len(&self) -> usize {
        read(&self.tables).by_topic.len()
    }

    /// The channel with id `id`.
    pub fn by_id(&self, id: u64) -> Option<Arc<Channel>> {
        read(&self.tables).by_id.get(&id).cloned()
    }

    /// Calls `f` with every channel, in id order, while no channel can be
    /// created: a viewer registered inside `f` is advertised every channel
    /// exactly once (here, or by [`ChannelTable::get_or_create`]'s callback).
    pub fn with_all<R>(&self, f: impl FnOnce(&[&Channel]) -> R) -> R {
        let tables = read(&self.tables);
        let mut all: Vec<&Channel> = tables.by_id.values().map(|c| &**c).collect();
        all.sort_by_key(|c| c.id);
        f(&all)
    }

    /// The channel for `topic`, created on first use, when `created` is
    /// called with it before any other thread can see it. `None` when the
    /// topic already carries another encoding or schema name (reported once
    /// per topic). The first use also decides whether it is latched.
    pub fn get_or_create(
        &self,
        topic: &str,
        spec: ChannelSpec<'_>,
        created: impl FnOnce(&Channel),
    ) -> Option<Arc<Channel>> {
        let existing = read(&self.tables).by_topic.get(topic).cloned();
        let channel = match existing {
            Some(channel) => channel,
            None => self.create(topic, spec, created),
        };
        if channel.message_encoding == spec.message_encoding
            && channel.schema_name == spec.schema_name
        {
            return Some(channel);
        }
        if !channel.mismatch_reported.swap(true, Ordering::Relaxed) {
            tracing::warn!(
                topic,
                channel_encoding = channel.message_encoding,
                channel_schema = %channel.schema_name,
                message_encoding = spec.message_encoding,
                message_schema = spec.schema_name,
                "live: dropping messages whose encoding or schema differs from the topic's first message (reported once per topic)"
            );
        }
        None
    }

    /// Creates the channel for `topic` unless another thread just did.
    fn create(
        &self,
        topic: &str,
        spec: ChannelSpec<'_>,
        created: impl FnOnce(&Channel),
    ) -> Arc<Channel> {
        let mut tables = write(&self.tables);
        if let Some(channel) = tables.by_topic.get(topic) {
            return channel.clone();
        }
        tables.next_id += 1;
        let channel = Arc::new(Channel {
            id: tables.next_id,
            topic: topic.to_owned(),
            message_encoding: spec.message_encoding,
            schema_name: spec.schema_name.to_owned(),
            schema_encoding: spec.schema_encoding,
            schema: spec.schema_data.to_owned(),
            subscribers: RwLock::new(Vec::new()),
            latest: spec.latched.then(|| Mutex::new(None)),
            mismatch_reported: AtomicBool::new(false),
        });
        tables.by_topic.insert(topic.to_owned(), channel.clone());
        tables.by_id.insert(channel.id, channel.clone());
        tracing::debug!(
            topic,
            encoding = spec.message_encoding,
            schema = spec.schema_name,
            channel_id = channel.id,
            latched = spec.latched,
            "live: channel created"
        );
        created(&channel);
        channel
    }
}
