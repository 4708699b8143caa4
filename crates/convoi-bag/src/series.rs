//! Where a recorder writes: one file, a series of files that starts a new
//! one when the current reaches a size or an age (each file complete on its
//! own, with its summary, index and the metadata records), or nowhere (only
//! the live view's tap).

use crate::error::BagError;
use crate::recorder::RecorderStats;
use crate::writer::{BagOptions, BagWriter};
use convoi_ros::node::Qos;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How a series of files is cut.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesOptions {
    /// The directory the files go to.
    pub directory: PathBuf,
    /// File names are `<prefix>-<unix seconds>-<index>.mcap`.
    pub prefix: String,
    /// How each file is written.
    pub bag: BagOptions,
    /// Start a new file once this many payload bytes are in the current one.
    pub max_bytes: Option<u64>,
    /// Start a new file once the current one is this old.
    pub max_duration: Option<Duration>,
}

/// A series of files being written.
#[derive(Debug)]
pub struct Series {
    options: SeriesOptions,
    /// None after a failed write, until a new file is started.
    current: Option<BagWriter>,
    /// The file being written, or the last one.
    current_path: PathBuf,
    opened: Instant,
    started_unix: u64,
    index: u32,
    done: Vec<PathBuf>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
}

impl Series {
    /// Creates the directory (if needed) and the first file.
    pub fn start(options: SeriesOptions) -> Result<Self, BagError> {
        std::fs::create_dir_all(&options.directory).map_err(|e| BagError::Io {
            path: options.directory.clone(),
            message: e.to_string(),
        })?;
        let started_unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let current_path = file_name(&options, started_unix, 0);
        let current = BagWriter::create(&current_path, options.bag.clone())?;
        Ok(Self {
            options,
            current: Some(current),
            current_path,
            opened: Instant::now(),
            started_unix,
            index: 0,
            done: Vec::new(),
            metadata: Vec::new(),
        })
    }

    /// The file being written (after a failed write: the last one).
    pub fn current_path(&self) -> &std::path::Path {
        &self.current_path
    }

    /// Gives the current file up after a failed write (it stays as the
    /// failure left it, readable up to its last complete chunk).
    fn abandon(&mut self) {
        if let Some(w) = self.current.take() {
            self.done.push(w.abandon());
        }
    }

    /// Starts the next file after a failed write, with the metadata
    /// records, and flushes it: an error (the disk still full) removes it.
    fn restart(&mut self, stats: &RecorderStats) -> Result<(), BagError> {
        self.abandon();
        self.index += 1;
        let path = file_name(&self.options, self.started_unix, self.index);
        let started = (|| {
            let mut w = BagWriter::create(&path, self.options.bag.clone())?;
            for (name, entries) in &self.metadata {
                w.metadata(name, entries.clone())?;
            }
            w.flush()?;
            Ok(w)
        })();
        match started {
            Ok(w) => {
                self.current = Some(w);
                self.current_path = path;
                self.opened = Instant::now();
                stats.files.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(e) => {
                // It holds nothing: the disk is full, or the directory gone.
                let _ = std::fs::remove_file(&path);
                Err(e)
            }
        }
    }

    fn rotate_if_due(&mut self, stats: &RecorderStats) -> Result<(), BagError> {
        let Some(current) = &self.current else {
            return Ok(());
        };
        let by_size = self.options.max_bytes.is_some_and(|m| current.bytes() >= m);
        let by_age = self
            .options
            .max_duration
            .is_some_and(|d| self.opened.elapsed() >= d);
        if !(by_size || by_age) || current.messages() == 0 {
            return Ok(());
        }
        self.index += 1;
        let next_path = file_name(&self.options, self.started_unix, self.index);
        let next = BagWriter::create(&next_path, self.options.bag.clone())?;
        let old = self.current.replace(next);
        self.current_path = next_path;
        self.opened = Instant::now();
        stats.files.fetch_add(1, Ordering::Relaxed);
        if let Some(old) = old {
            let path = old.finish()?;
            tracing::info!(
                "recording: {} complete, continuing in {}",
                path.display(),
                self.current_path.display()
            );
            self.done.push(path);
        }
        for (name, entries) in &self.metadata {
            if let Some(w) = self.current.as_mut() {
                w.metadata(name, entries.clone())?;
            }
        }
        Ok(())
    }
}

fn file_name(o: &SeriesOptions, unix: u64, index: u32) -> PathBuf {
    o.directory
        .join(format!("{}-{unix}-{index:03}.mcap", o.prefix))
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
            Target::Series(s) => s.current.as_mut(),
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
            s.metadata.push((name.to_string(), entries.clone()));
        }
        self.writer().map_or(Ok(()), |w| w.metadata(name, entries))
    }

    /// The writer to write to next (a series first starts a new file when due).
    fn next_writer(&mut self, stats: &RecorderStats) -> Result<Option<&mut BagWriter>, BagError> {
        if let Target::Series(s) = self {
            s.rotate_if_due(stats)?;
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
            Target::Series(s) => Some(s.restart(stats)),
            _ => None,
        }
    }

    /// Finishes the file being written; returns every file of the target.
    pub fn finish(self) -> Result<Vec<PathBuf>, BagError> {
        match self {
            Target::File(w) => Ok(vec![w.finish()?]),
            Target::Series(mut s) => {
                if let Some(w) = s.current.take() {
                    s.done.push(w.finish()?);
                }
                Ok(s.done)
            }
            Target::None => Ok(Vec::new()),
        }
    }
}
