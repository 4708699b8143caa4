//! The recorder: a thread that owns the [`BagWriter`] and takes messages
//! from a bounded queue. Handing a message over never waits — when the disk
//! is slow and the queue is full the message is dropped and counted, and the
//! robot does not slow down. The thread does the CDR encoding, compression
//! and writing; SIGTERM's path ([`Recorder::finish`]) drains the queue and
//! writes the summary and index. It writes one file, or a series that
//! starts a new file at a size or an age ([`crate::Series`]); it can also hand
//! every encoded message to a [`Tap`] (the live view).

use crate::error::BagError;
use crate::series::Target;
use crate::writer::BagWriter;
use convoi_ros::msgs::RosMessage;
use convoi_ros::node::Qos;
use std::collections::{BTreeMap, HashSet};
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
    /// A metadata record (written again at the start of each file of a series).
    Metadata {
        /// Its name.
        name: String,
        /// Its entries.
        entries: BTreeMap<String, String>,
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
    /// Files started (a series starts a new one at its size or age limit).
    pub files: AtomicU64,
}

/// Something that sees every encoded message as the recorder writes it (the
/// live view). Called on the recorder thread: it must not block.
pub trait Tap: Send {
    /// A ROS message as CDR (with its encapsulation header), of type
    /// `type_name` (`package/msg/Type`) whose `.msg` text is `definition`.
    fn ros(&mut self, topic: &str, type_name: &str, definition: &str, log_time: u64, cdr: &[u8]);
    /// A JSON record following `schema` (named `schema_name`).
    fn json(&mut self, topic: &str, schema_name: &str, schema: &str, log_time: u64, json: &[u8]);
}

/// How the recorder runs.
#[derive(Default)]
pub struct RecorderOptions {
    /// Messages waiting before new ones are dropped.
    pub capacity: usize,
    /// Topics not written to the file (the tap still sees them).
    pub exclude: HashSet<String>,
    /// Sees every message.
    pub tap: Option<Box<dyn Tap>>,
    /// Runs first on the recorder thread (the daemon lowers its priority
    /// and keeps it off the control thread's CPUs).
    pub on_start: Option<Box<dyn FnOnce() + Send>>,
}

/// A handle to the recorder thread; clone the [`RecorderHandle`] to record
/// from several threads.
pub struct Recorder {
    tx: Option<SyncSender<Item>>,
    thread: Option<JoinHandle<Result<Target, BagError>>>,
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

    /// Queues a metadata record (each file of a series gets it); never waits.
    pub fn metadata(&self, name: &str, entries: BTreeMap<String, String>) {
        self.put(Item::Metadata {
            name: name.to_string(),
            entries,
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
        Self::start_with(
            Target::File(writer),
            RecorderOptions {
                capacity,
                ..RecorderOptions::default()
            },
        )
    }

    /// Starts the recorder thread on `target` (one file, a series of files,
    /// or none: only the tap).
    pub fn start_with(target: Target, options: RecorderOptions) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel(options.capacity.max(1));
        let stats = Arc::new(RecorderStats::default());
        if !matches!(target, Target::None) {
            stats.files.store(1, Ordering::Relaxed);
        }
        let s = stats.clone();
        let thread = std::thread::Builder::new()
            .name("convoi-recorder".into())
            .spawn(move || run(target, options, rx, &s))?;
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
    /// file; returns the files written (none without a file target).
    /// Handles still held elsewhere may go on putting: what they put after
    /// this is dropped (and counted).
    pub fn finish(mut self) -> Result<Vec<std::path::PathBuf>, BagError> {
        if let Some(tx) = self.tx.take() {
            // The recorder is draining the queue: this waits at most for the
            // messages before it.
            let _ = tx.send(Item::Finish);
        }
        let target = match self.thread.take().map(|t| t.join()) {
            Some(Ok(w)) => w?,
            _ => {
                return Err(BagError::Thread("it panicked".into()));
            }
        };
        target.finish()
    }
}

fn run(
    mut target: Target,
    mut options: RecorderOptions,
    rx: Receiver<Item>,
    stats: &RecorderStats,
) -> Result<Target, BagError> {
    if let Some(f) = options.on_start.take() {
        f();
    }
    let mut logged = false;
    let mut definitions: std::collections::HashMap<String, String> = Default::default();
    loop {
        let item = match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(item) => item,
            // Nothing for a while: close the chunk, so a killed process loses little.
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                target.flush()?;
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return Ok(target),
        };
        let result = match item {
            Item::Finish => return Ok(target),
            Item::Metadata { name, entries } => target.metadata(&name, entries),
            Item::Ros {
                topic,
                type_name,
                qos,
                log_time,
                publish_time,
                encode,
            } => {
                let to_file = !matches!(target, Target::None) && !options.exclude.contains(&topic);
                if !to_file && options.tap.is_none() {
                    continue;
                }
                match encode() {
                    Some(bytes) => {
                        if let Some(tap) = options.tap.as_mut() {
                            let definition =
                                definitions.entry(type_name.clone()).or_insert_with(|| {
                                    crate::schema::ros2msg(&type_name).unwrap_or_default()
                                });
                            tap.ros(&topic, &type_name, definition, log_time, &bytes);
                        }
                        if to_file {
                            target.write_ros(
                                &topic,
                                &type_name,
                                qos,
                                log_time,
                                publish_time,
                                &bytes,
                                stats,
                            )
                        } else {
                            continue;
                        }
                    }
                    None => Err(BagError::UnknownType(format!(
                        "{type_name}: does not encode"
                    ))),
                }
            }
            Item::Json {
                topic,
                schema_name,
                schema,
                log_time,
                json,
            } => {
                if let Some(tap) = options.tap.as_mut() {
                    tap.json(&topic, &schema_name, schema, log_time, json.as_bytes());
                }
                if matches!(target, Target::None) || options.exclude.contains(&topic) {
                    continue;
                }
                target.write_json(
                    &topic,
                    &schema_name,
                    schema,
                    log_time,
                    json.as_bytes(),
                    stats,
                )
            }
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
