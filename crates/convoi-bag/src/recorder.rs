//! The recorder: a thread that owns the [`BagWriter`] and takes messages
//! from a bounded queue. Handing a message over never waits — when the disk
//! is slow and the queue is full the message is dropped and counted, and the
//! robot does not slow down. The thread does the CDR encoding, compression
//! and writing; SIGTERM's path ([`Recorder::finish`]) drains the queue and
//! writes the summary and index.

use crate::error::BagError;
use crate::writer::BagWriter;
use convoi_ros::msgs::RosMessage;
use convoi_ros::node::Qos;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

/// One thing to record.
enum Item {
    /// Finish: write what is queued before this, then stop.
    Finish,
    /// A ROS message, encoded on the recorder thread.
    Ros {
        /// Topic.
        topic: String,
        /// `package/msg/Type`.
        type_name: String,
        /// QoS it was offered with.
        qos: Qos,
        /// Log time, ns.
        log_time: u64,
        /// Header stamp, ns.
        publish_time: u64,
        /// Encodes the message (CDR with its header).
        encode: Box<dyn FnOnce() -> Option<Vec<u8>> + Send>,
    },
    /// A JSON record (a decision) on a channel with a JSON Schema.
    Json {
        /// Topic.
        topic: String,
        /// Schema name.
        schema_name: String,
        /// The JSON Schema.
        schema: &'static str,
        /// Log time, ns.
        log_time: u64,
        /// The JSON text.
        json: String,
    },
}

/// Counters of a recorder.
#[derive(Debug, Default)]
pub struct RecorderStats {
    /// Messages written.
    pub written: AtomicU64,
    /// Messages dropped because the queue was full.
    pub dropped: AtomicU64,
    /// Messages that could not be written (their error is logged once).
    pub failed: AtomicU64,
}

/// A handle to the recorder thread; clone the [`RecorderHandle`] to record
/// from several threads.
pub struct Recorder {
    tx: Option<SyncSender<Item>>,
    thread: Option<JoinHandle<Result<BagWriter, BagError>>>,
    stats: Arc<RecorderStats>,
}

/// Where threads hand their messages to the recorder.
#[derive(Clone)]
pub struct RecorderHandle {
    tx: SyncSender<Item>,
    stats: Arc<RecorderStats>,
}

impl std::fmt::Debug for RecorderHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecorderHandle")
            .field("dropped", &self.stats.dropped.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl RecorderHandle {
    /// Queues `msg` for `topic`; never waits (a full queue drops it).
    pub fn ros<M: RosMessage + Send>(
        &self,
        topic: &str,
        qos: Qos,
        log_time: u64,
        publish_time: u64,
        msg: M,
    ) {
        self.put(Item::Ros {
            topic: topic.to_string(),
            type_name: M::type_name(),
            qos,
            log_time,
            publish_time,
            encode: Box::new(move || convoi_ros::cdr::encode(&msg).ok()),
        });
    }

    /// Queues a JSON record; never waits.
    pub fn json(
        &self,
        topic: &str,
        schema_name: &str,
        schema: &'static str,
        log_time: u64,
        json: String,
    ) {
        self.put(Item::Json {
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            schema,
            log_time,
            json,
        });
    }

    fn put(&self, item: Item) {
        match self.tx.try_send(item) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl Recorder {
    /// Starts the recorder thread on `writer` with a queue of `capacity` items.
    pub fn start(writer: BagWriter, capacity: usize) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel(capacity.max(1));
        let stats = Arc::new(RecorderStats::default());
        let s = stats.clone();
        let thread = std::thread::Builder::new()
            .name("convoi-recorder".into())
            .spawn(move || run(writer, rx, &s))?;
        Ok(Self {
            tx: Some(tx),
            thread: Some(thread),
            stats,
        })
    }

    /// A handle to record with.
    pub fn handle(&self) -> Option<RecorderHandle> {
        self.tx.as_ref().map(|tx| RecorderHandle {
            tx: tx.clone(),
            stats: self.stats.clone(),
        })
    }

    /// The counters.
    pub fn stats(&self) -> Arc<RecorderStats> {
        self.stats.clone()
    }

    /// Writes what is queued, then the summary and index, and closes the
    /// file. Handles still held elsewhere may go on putting: what they put
    /// after this is dropped (and counted).
    pub fn finish(mut self) -> Result<std::path::PathBuf, BagError> {
        if let Some(tx) = self.tx.take() {
            // The recorder is draining the queue: this waits at most for the
            // messages before it.
            let _ = tx.send(Item::Finish);
        }
        let writer = match self.thread.take().map(|t| t.join()) {
            Some(Ok(w)) => w?,
            _ => {
                return Err(BagError::Thread("it panicked".into()));
            }
        };
        writer.finish()
    }
}

fn run(
    mut writer: BagWriter,
    rx: Receiver<Item>,
    stats: &RecorderStats,
) -> Result<BagWriter, BagError> {
    let mut logged = false;
    loop {
        let item = match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(item) => item,
            // Nothing for a while: close the chunk, so a killed process loses little.
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                writer.flush()?;
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return Ok(writer),
        };
        let result = match item {
            Item::Finish => return Ok(writer),
            Item::Ros {
                topic,
                type_name,
                qos,
                log_time,
                publish_time,
                encode,
            } => writer
                .ros_channel(&topic, &type_name, qos)
                .and_then(|()| match encode() {
                    Some(bytes) => writer.write(&topic, log_time, publish_time, &bytes),
                    None => Err(BagError::UnknownType(format!(
                        "{type_name}: does not encode"
                    ))),
                }),
            Item::Json {
                topic,
                schema_name,
                schema,
                log_time,
                json,
            } => writer
                .json_channel(&topic, &schema_name, schema)
                .and_then(|()| writer.write(&topic, log_time, log_time, json.as_bytes())),
        };
        match result {
            Ok(()) => {
                stats.written.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                stats.failed.fetch_add(1, Ordering::Relaxed);
                if !logged {
                    logged = true;
                    tracing::warn!("recording: {e} (logged once; later failures are counted)");
                }
            }
        }
    }
}
