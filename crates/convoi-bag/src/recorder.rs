//! The recorder: a thread that owns the [`BagWriter`] and takes messages
//! from a bounded queue. Handing a message over never waits — when the disk
//! is slow and the queue is full the message is dropped and counted, and the
//! robot does not slow down. The thread does the CDR encoding, compression
//! and writing; SIGTERM's path ([`Recorder::finish`]) drains the queue and
//! writes the summary and index. It writes ([`Target`]) one file, or a
//! series that starts a new file at a size or an age ([`crate::Series`]), or
//! nowhere; it can also hand every encoded message to a [`Tap`] (the live
//! view).
//!
//! A failed write (a full disk) is named in the log and in
//! [`RecorderStats::status`]; the file is given up as the failure left it
//! and a series tries a new file after 1 s, doubling the wait up to 30 s
//! ([`crate::recording`]); what comes meanwhile is counted, not written.

use crate::error::BagError;
use crate::recording::{Backoff, Health, RecordingState, RecordingStatus};
use crate::series::Series;
use crate::writer::BagWriter;
use convoi_msgs::msgs::RosMessage;
use convoi_msgs::qos::Qos;
use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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
    /// Messages that could not be written: a failed write (named in the log
    /// and the status), messages while the recorder waits to retry, and
    /// other errors (logged once).
    pub failed: AtomicU64,
    /// Files started (a series starts a new one at its size or age limit).
    pub files: AtomicU64,
    /// New files tried after failed writes.
    pub retries: AtomicU64,
    health: Mutex<Health>,
}

impl RecorderStats {
    fn health(&self) -> MutexGuard<'_, Health> {
        self.health.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The recording as the status shows it.
    pub fn status(&self) -> RecordingStatus {
        let h = self.health().clone();
        let now = Instant::now();
        RecordingStatus {
            state: h.state,
            file: h.file,
            error: h.error,
            retries: self.retries.load(Ordering::Relaxed),
            retry_in_s: h
                .retry_at
                .map(|t| (t.saturating_duration_since(now).as_secs_f64() * 10.0).round() / 10.0),
            written: self.written.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
            failed: self.failed.load(Ordering::Relaxed),
            files: self.files.load(Ordering::Relaxed),
        }
    }

    fn set(
        &self,
        state: RecordingState,
        target: &Target,
        error: Option<String>,
        retry_at: Option<Instant>,
    ) {
        *self.health() = Health {
            state,
            file: target.path().map(std::path::Path::to_path_buf),
            error,
            retry_at,
        };
    }
}

/// Where the recorder writes.
#[derive(Debug)]
// One per recorder, moved once onto its thread: its size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Target {
    /// One file.
    File(BagWriter),
    /// A series of files.
    Series(Series),
    /// No file (only the tap sees the messages).
    None,
}

impl Target {
    fn writer(&mut self) -> Option<&mut BagWriter> {
        match self {
            Target::File(w) => Some(w),
            Target::Series(s) => s.writer(),
            Target::None => None,
        }
    }

    /// Closes the current chunk.
    pub(crate) fn flush(&mut self) -> Result<(), BagError> {
        self.writer().map_or(Ok(()), BagWriter::flush)
    }

    pub(crate) fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        if let Target::Series(s) = self {
            s.keep_metadata(name, entries.clone());
        }
        self.writer().map_or(Ok(()), |w| w.metadata(name, entries))
    }

    /// The writer to write to next (a series first starts a new file when due).
    fn next_writer(&mut self, stats: &RecorderStats) -> Result<Option<&mut BagWriter>, BagError> {
        if let Target::Series(s) = self {
            s.rotate_if_due(&stats.files)?;
        }
        Ok(self.writer())
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn write_ros(
        &mut self,
        topic: &str,
        type_name: &str,
        qos: Qos,
        log_time: u64,
        publish_time: u64,
        bytes: &[u8],
        stats: &RecorderStats,
    ) -> Result<(), BagError> {
        let Some(w) = self.next_writer(stats)? else {
            return Ok(());
        };
        w.ros_channel(topic, type_name, qos)?;
        w.write(topic, log_time, publish_time, bytes)
    }

    pub(crate) fn write_json(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
        log_time: u64,
        json: &[u8],
        stats: &RecorderStats,
    ) -> Result<(), BagError> {
        let Some(w) = self.next_writer(stats)? else {
            return Ok(());
        };
        w.json_channel(topic, schema_name, schema)?;
        w.write(topic, log_time, log_time, json)
    }

    /// The file being written (or, after a failed write, the last one).
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            Target::File(w) => Some(w.path()),
            Target::Series(s) => Some(s.current_path()),
            Target::None => None,
        }
    }

    /// After a failed write: gives the current file up (a series; one file
    /// is finished or given up by the recorder).
    pub(crate) fn abandon(&mut self) {
        if let Target::Series(s) = self {
            s.abandon();
        }
    }

    /// After a failed write: starts a new file (a series), `None` where
    /// there is none to start (one file, or no file).
    pub(crate) fn restart(&mut self, stats: &RecorderStats) -> Option<Result<(), BagError>> {
        match self {
            Target::Series(s) => Some(s.restart(&stats.files)),
            _ => None,
        }
    }

    /// Finishes the file being written; returns every file of the target.
    pub fn finish(self) -> Result<Vec<PathBuf>, BagError> {
        match self {
            Target::File(w) => Ok(vec![w.finish()?]),
            Target::Series(s) => s.finish(),
            Target::None => Ok(Vec::new()),
        }
    }
}

/// Something that sees every encoded message as the recorder writes it (the
/// live view). Called on the recorder thread: it must not block.
pub trait Tap: Send {
    /// A ROS message as CDR (with its encapsulation header), of type
    /// `type_name` (`package/msg/Type`) whose `.msg` text is `definition`,
    /// offered with `qos` (the live view keeps the latest message of a
    /// [`Qos::Latched`] topic for viewers that come later).
    fn ros(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos: Qos,
        log_time: u64,
        cdr: &[u8],
    );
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
            encode: Box::new(move || convoi_msgs::cdr::encode(&msg).ok()),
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
            stats.set(RecordingState::Recording, &target, None, None);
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
    let mut health = Writing::new();
    loop {
        let item = match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(item) => item,
            // Nothing for a while: close the chunk, so a killed process loses little.
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                health.try_again_if_due(&mut target, stats);
                if health.writing()
                    && let Err(e) = target.flush()
                {
                    health.failed(e, &mut target, stats);
                }
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        };
        health.try_again_if_due(&mut target, stats);
        let writing = health.writing();
        let result = match item {
            Item::Finish => break,
            Item::Metadata { name, entries } if writing || health.backoff.waiting() => {
                // While waiting, a series keeps it for its next file.
                target.metadata(&name, entries)
            }
            Item::Metadata { .. } => continue,
            Item::Ros {
                topic,
                type_name,
                qos,
                log_time,
                publish_time,
                encode,
            } => {
                let for_file = !matches!(target, Target::None) && !options.exclude.contains(&topic);
                let to_file = for_file && writing;
                if for_file && !writing {
                    stats.failed.fetch_add(1, Ordering::Relaxed);
                }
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
                            tap.ros(&topic, &type_name, definition, qos, log_time, &bytes);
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
                if !writing {
                    stats.failed.fetch_add(1, Ordering::Relaxed);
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
            Err(e) if e.is_io() => {
                stats.failed.fetch_add(1, Ordering::Relaxed);
                health.failed(e, &mut target, stats);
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
    // One file given up: finishing it would write a summary after a chunk
    // the failure cut; it stays as it is, and finish says why.
    if let Some(e) = health.gave_up.take() {
        if let Target::File(w) = std::mem::replace(&mut target, Target::None) {
            w.abandon();
        }
        return Err(e);
    }
    Ok(target)
}

/// Whether the recorder writes, and when it tries again after a failure.
struct Writing {
    backoff: Backoff,
    /// The failure that ended a one-file recording.
    gave_up: Option<BagError>,
    /// `failed` when the current outage began.
    failed_before: u64,
}

impl Writing {
    fn new() -> Self {
        Self {
            backoff: Backoff::new(),
            gave_up: None,
            failed_before: 0,
        }
    }

    fn writing(&self) -> bool {
        !self.backoff.waiting() && self.gave_up.is_none()
    }

    /// A write failed with `e` (the file system refused).
    fn failed(&mut self, e: BagError, target: &mut Target, stats: &RecorderStats) {
        let gave_up = target
            .path()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        match target {
            Target::Series(_) => {
                target.abandon();
                let at = self.backoff.failed(Instant::now());
                self.failed_before = stats.failed.load(Ordering::Relaxed);
                tracing::warn!(
                    "recording: {e}; {gave_up} is given up as it is (readable up to its last complete chunk); a new file in {:.0} s, then at longer waits (up to {} s) until one can be written",
                    at.saturating_duration_since(Instant::now())
                        .as_secs_f64()
                        .ceil(),
                    crate::recording::MAX_RETRY.as_secs()
                );
                stats.set(
                    RecordingState::Retrying,
                    target,
                    Some(e.to_string()),
                    Some(at),
                );
            }
            Target::File(_) => {
                tracing::error!(
                    "recording: {e}; {gave_up} is given up as it is (one file: not retried)"
                );
                stats.set(RecordingState::Failed, target, Some(e.to_string()), None);
                self.gave_up = Some(e);
            }
            Target::None => {}
        }
    }

    /// Starts a new file if a failure's wait is over.
    fn try_again_if_due(&mut self, target: &mut Target, stats: &RecorderStats) {
        if !self.backoff.due(Instant::now()) {
            return;
        }
        let n = stats.retries.fetch_add(1, Ordering::Relaxed) + 1;
        match target.restart(stats) {
            Some(Ok(())) => {
                self.backoff.recovered();
                let lost = stats.failed.load(Ordering::Relaxed) - self.failed_before;
                tracing::info!(
                    "recording: resumed in {} after {n} retries; {lost} messages were not written meanwhile",
                    target
                        .path()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default()
                );
                stats.set(RecordingState::Recording, target, None, None);
            }
            Some(Err(e)) => {
                let at = self.backoff.failed(Instant::now());
                tracing::debug!("recording: retry {n}: {e}");
                stats.set(
                    RecordingState::Retrying,
                    target,
                    Some(e.to_string()),
                    Some(at),
                );
            }
            None => {}
        }
    }
}
