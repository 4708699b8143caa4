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
    current: BagWriter,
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
        let current =
            BagWriter::create(&file_name(&options, started_unix, 0), options.bag.clone())?;
        Ok(Self {
            options,
            current,
            opened: Instant::now(),
            started_unix,
            index: 0,
            done: Vec::new(),
            metadata: Vec::new(),
        })
    }

    /// The file being written.
    pub fn current_path(&self) -> &std::path::Path {
        self.current.path()
    }

    fn rotate_if_due(&mut self, stats: &RecorderStats) -> Result<(), BagError> {
        let by_size = self
            .options
            .max_bytes
            .is_some_and(|m| self.current.bytes() >= m);
        let by_age = self
            .options
            .max_duration
            .is_some_and(|d| self.opened.elapsed() >= d);
        if !(by_size || by_age) || self.current.messages() == 0 {
            return Ok(());
        }
        self.index += 1;
        let next = BagWriter::create(
            &file_name(&self.options, self.started_unix, self.index),
            self.options.bag.clone(),
        )?;
        let old = std::mem::replace(&mut self.current, next);
        self.opened = Instant::now();
        stats.files.fetch_add(1, Ordering::Relaxed);
        let path = old.finish()?;
        tracing::info!(
            "recording: {} complete, continuing in {}",
            path.display(),
            self.current.path().display()
        );
        self.done.push(path);
        for (name, entries) in &self.metadata {
            self.current.metadata(name, entries.clone())?;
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
            Target::Series(s) => Some(&mut s.current),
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

    /// Finishes the file being written; returns every file of the target.
    pub fn finish(self) -> Result<Vec<PathBuf>, BagError> {
        match self {
            Target::File(w) => Ok(vec![w.finish()?]),
            Target::Series(mut s) => {
                let last = s.current.finish()?;
                s.done.push(last);
                Ok(s.done)
            }
            Target::None => Ok(Vec::new()),
        }
    }
}
