//! A series of files that starts a new one when the current reaches a size
//! or an age (each file complete on its own, with its summary, index and the
//! metadata records): one of the places a recorder writes to
//! ([`crate::Target`]).

use crate::error::BagError;
use crate::writer::{BagOptions, BagWriter};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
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

    /// The file being written, `None` after a failed write until a new one
    /// is started.
    pub(crate) fn writer(&mut self) -> Option<&mut BagWriter> {
        self.current.as_mut()
    }

    /// Keeps a metadata record to write again at the start of each new file.
    pub(crate) fn keep_metadata(&mut self, name: &str, entries: BTreeMap<String, String>) {
        self.metadata.push((name.to_string(), entries));
    }

    /// Finishes the file being written; returns every file of the series.
    pub(crate) fn finish(mut self) -> Result<Vec<PathBuf>, BagError> {
        if let Some(w) = self.current.take() {
            self.done.push(w.finish()?);
        }
        Ok(self.done)
    }

    /// Gives the current file up after a failed write (it stays as the
    /// failure left it, readable up to its last complete chunk).
    pub(crate) fn abandon(&mut self) {
        if let Some(w) = self.current.take() {
            self.done.push(w.abandon());
        }
    }

    /// Starts the next file after a failed write, with the metadata
    /// records, and flushes it: an error (the disk still full) removes it.
    /// `files` counts the files started.
    pub(crate) fn restart(&mut self, files: &AtomicU64) -> Result<(), BagError> {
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
                files.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(e) => {
                // It holds nothing: the disk is full, or the directory gone.
                let _ = std::fs::remove_file(&path);
                Err(e)
            }
        }
    }

    /// Starts a new file when the current one has reached its size or age
    /// (and holds a message); `files` counts the files started.
    pub(crate) fn rotate_if_due(&mut self, files: &AtomicU64) -> Result<(), BagError> {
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
        files.fetch_add(1, Ordering::Relaxed);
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
