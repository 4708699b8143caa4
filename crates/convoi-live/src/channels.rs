//! The server's channels, one per topic, created on a topic's first use.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, RwLock};

use foxglove::{Context, RawChannel, Schema};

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
}

/// One topic's channel and the kind of data it was created for.
#[derive(Debug)]
struct TopicChannel {
    channel: Arc<RawChannel>,
    message_encoding: &'static str,
    schema_name: String,
    /// Set once a mismatched publish was reported, so the log is not flooded.
    mismatch_reported: AtomicBool,
}

/// The channels of one foxglove [`Context`], by topic.
#[derive(Debug)]
pub(crate) struct ChannelTable {
    context: Arc<Context>,
    by_topic: RwLock<HashMap<String, Arc<TopicChannel>>>,
}

impl ChannelTable {
    /// An empty table whose channels live in `context`.
    pub(crate) fn new(context: Arc<Context>) -> Self {
        ChannelTable {
            context,
            by_topic: RwLock::new(HashMap::new()),
        }
    }

    /// The number of topics that have a channel.
    pub(crate) fn len(&self) -> usize {
        self.by_topic
            .read()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .len()
    }

    /// The channel for `topic`, created (and so advertised to clients) on
    /// first use. `None` when the topic already carries another encoding or
    /// schema name (reported once per topic) or the SDK refused the channel.
    pub(crate) fn get_or_create(
        &self,
        topic: &str,
        spec: ChannelSpec<'_>,
    ) -> Option<Arc<RawChannel>> {
        let existing = self
            .by_topic
            .read()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .get(topic)
            .cloned();
        let entry = match existing {
            Some(entry) => entry,
            None => self.create(topic, spec)?,
        };
        if entry.message_encoding == spec.message_encoding && entry.schema_name == spec.schema_name
        {
            return Some(entry.channel.clone());
        }
        if !entry.mismatch_reported.swap(true, Ordering::Relaxed) {
            tracing::warn!(
                topic,
                channel_encoding = entry.message_encoding,
                channel_schema = %entry.schema_name,
                message_encoding = spec.message_encoding,
                message_schema = spec.schema_name,
                "live: dropping messages whose encoding or schema differs from the topic's first message (reported once per topic)"
            );
        }
        None
    }

    /// Creates the channel for `topic` unless another thread just did.
    fn create(&self, topic: &str, spec: ChannelSpec<'_>) -> Option<Arc<TopicChannel>> {
        let mut by_topic = self
            .by_topic
            .write()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(entry) = by_topic.get(topic) {
            return Some(entry.clone());
        }
        let schema = Schema::new(
            spec.schema_name,
            spec.schema_encoding,
            spec.schema_data.as_bytes().to_vec(),
        );
        let channel = match self
            .context
            .channel_builder(topic)
            .message_encoding(spec.message_encoding)
            .schema(schema)
            .build_raw()
        {
            Ok(channel) => channel,
            Err(e) => {
                tracing::warn!(topic, error = %e, "live: cannot create a channel");
                return None;
            }
        };
        tracing::debug!(
            topic,
            encoding = spec.message_encoding,
            schema = spec.schema_name,
            channel_id = u64::from(channel.id()),
            "live: channel created"
        );
        let entry = Arc::new(TopicChannel {
            channel,
            message_encoding: spec.message_encoding,
            schema_name: spec.schema_name.to_owned(),
            mismatch_reported: AtomicBool::new(false),
        });
        by_topic.insert(topic.to_owned(), entry.clone());
        Some(entry)
    }
}
