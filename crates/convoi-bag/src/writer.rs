//! The MCAP file: the `ros2` profile (ROS messages as `cdr` with `ros2msg`
//! schemas named `package/msg/Type` and each channel's
//! `offered_qos_profiles`, as rosbag2 writes them), and JSON channels with a
//! JSON Schema for convoi's decisions. Chunked and zstd-compressed on the
//! calling thread (one compression thread: the recorder's); each chunk is
//! closed and flushed at least every `flush_interval`, so a file whose writer
//! is killed is readable up to its last complete chunk.

use crate::error::BagError;
use crate::qos::offered_qos_yaml;
use crate::schema::ros2msg;
use crate::sink::{DiskFull, Sink, SinkState, io_cause};
use convoi_msgs::qos::Qos;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How the file is written.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    /// zstd (default) or none.
    pub compress: bool,
    /// A chunk is closed at this many uncompressed bytes…
    pub chunk_size: u64,
    /// …or this long after its first message, whichever comes first.
    pub flush_interval: Duration,
    /// A test's full disk: while on, writes fail with ENOSPC.
    pub disk_full: Option<DiskFull>,
}

impl Default for BagOptions {
    fn default() -> Self {
        Self {
            compress: true,
            // Small chunks: each compression and each allocation of its
            // buffers is short (with `mlockall` every new page is faulted in
            // at once), and so is each write to the page cache.
            chunk_size: 1 << 20,
            flush_interval: Duration::from_secs(1),
            disk_full: None,
        }
    }
}

/// An MCAP file being written.
pub struct BagWriter {
    writer: mcap::Writer<BufWriter<Sink>>,
    /// Gives the file up; the last write error, named.
    sink: Arc<SinkState>,
    path: PathBuf,
    channels: HashMap<String, (u16, u32)>,
    options: BagOptions,
    chunk_started: Option<Instant>,
    bytes: u64,
    messages: u64,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("path", &self.path)
            .field("messages", &self.messages)
            .finish_non_exhaustive()
    }
}

/// Bytes handed to the kernel per `write`: a short system call each, so the
/// page-cache copy never holds a CPU for long.
const WRITE_BYTES: usize = 64 << 10;

/// The MCAP header's `library` string.
pub const LIBRARY: &str = concat!("convoi ", env!("CARGO_PKG_VERSION"), " (mcap crate)");

impl BagWriter {
    /// Creates `path` (truncating it).
    pub fn create(path: &Path, options: BagOptions) -> Result<Self, BagError> {
        let io = |e: std::io::Error| BagError::Io {
            path: path.to_path_buf(),
            message: io_cause(&e),
        };
        let file = File::create(path).map_err(io)?;
        let (sink, state) = Sink::new(file, options.disk_full.clone());
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(options.compress.then_some(mcap::Compression::Zstd))
            // zstd on the calling thread only: the mcap crate would start one
            // worker per CPU, on the control thread's core too.
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::with_capacity(WRITE_BYTES, sink))
            .map_err(|e| BagError::mcap(path, e))?;
        Ok(Self {
            writer,
            sink: state,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            options,
            chunk_started: None,
            bytes: 0,
            messages: 0,
        })
    }

    /// Adds (once) the channel of ROS topic `topic` with type `type_name`
    /// (`package/msg/Type`) as offered with `qos`.
    pub fn ros_channel(&mut self, topic: &str, type_name: &str, qos: Qos) -> Result<(), BagError> {
        if self.channels.contains_key(topic) {
            return Ok(());
        }
        let schema = ros2msg(type_name).ok_or_else(|| BagError::UnknownType(type_name.into()))?;
        let schema_id = self
            .writer
            .add_schema(type_name, "ros2msg", schema.as_bytes())
            .map_err(|e| self.error(e))?;
        let metadata =
            BTreeMap::from([("offered_qos_profiles".to_string(), offered_qos_yaml(qos))]);
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|e| self.error(e))?;
        self.channels.insert(topic.to_string(), (id, 0));
        Ok(())
    }

    /// Adds (once) a JSON channel `topic` whose messages follow `json_schema`
    /// (schema named `schema_name`).
    pub fn json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<(), BagError> {
        if self.channels.contains_key(topic) {
            return Ok(());
        }
        let schema_id = self
            .writer
            .add_schema(schema_name, "jsonschema", json_schema.as_bytes())
            .map_err(|e| self.error(e))?;
        let id = self
            .writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(|e| self.error(e))?;
        self.channels.insert(topic.to_string(), (id, 0));
        Ok(())
    }

    /// Writes one message on `topic` (a channel added before): `log_time`
    /// when it was received or made, `publish_time` its header stamp, both
    /// nanoseconds.
    pub fn write(
        &mut self,
        topic: &str,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let (id, seq) = self
            .channels
            .get_mut(topic)
            .ok_or_else(|| BagError::UnknownTopic(topic.into()))?;
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: *id,
            sequence: *seq,
            log_time,
            publish_time,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| self.error(e))?;
        self.bytes += data.len() as u64;
        self.messages += 1;
        let started = *self.chunk_started.get_or_insert_with(Instant::now);
        if started.elapsed() >= self.options.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes a metadata record `name` (e.g. which scenario a simulated run
    /// drove); the Python `mcap` reader and `mcap info` list them.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: entries,
            })
            .map_err(|e| self.error(e))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.chunk_started = None;
        self.writer.flush().map_err(|e| self.error(e))
    }

    /// Messages written.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Payload bytes written (before compression).
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// `e` as an error: a failed write named by its cause (a full disk is
    /// ENOSPC), whatever mcap made of it.
    fn error(&self, e: mcap::McapError) -> BagError {
        match self.sink.take_failure() {
            Some(cause) => BagError::Io {
                path: self.path.clone(),
                message: format!("writing: {cause}"),
            },
            None => BagError::mcap(&self.path, e),
        }
    }

    /// Gives the file up after a failed write: nothing more is written to
    /// it (it stays readable up to its last complete chunk, like the file
    /// of a killed writer); returns its path.
    pub fn abandon(self) -> PathBuf {
        self.sink.give_up();
        self.path.clone()
    }

    /// Writes the summary and the index and closes the file.
    pub fn finish(mut self) -> Result<PathBuf, BagError> {
        self.writer.finish().map_err(|e| self.error(e))?;
        Ok(self.path)
    }
}
