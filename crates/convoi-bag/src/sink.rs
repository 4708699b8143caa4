//! The file a [`crate::BagWriter`] writes to: a `File` that a writer given
//! up after a failed write stops writing to (so the file stays as the
//! failure left it, readable up to its last complete chunk), and that a
//! test can make fail as a full disk does ([`DiskFull`]). Also how a write
//! error is named.

use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// A stand-in for a full disk, for tests: while it is on, every write of a
/// writer whose [`crate::BagOptions::disk_full`] holds it fails as a full
/// disk's does (`std::io::ErrorKind::StorageFull`, ENOSPC); turned off, the
/// space is back. Clones share the switch.
#[derive(Debug, Clone, Default)]
pub struct DiskFull(Arc<AtomicBool>);

impl DiskFull {
    /// Turns the full disk on (`true`) or off.
    pub fn set(&self, full: bool) {
        self.0.store(full, Ordering::Relaxed);
    }

    fn is_full(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl PartialEq for DiskFull {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// What the writer and its sink share.
#[derive(Debug, Default)]
pub(crate) struct SinkState {
    /// Set when the writer is given up: writes are then dropped.
    dead: AtomicBool,
    /// The last write error, named ([`io_cause`]): mcap wraps some in its
    /// own errors whose text does not say which ("Record parse failed").
    failure: Mutex<Option<String>>,
}

impl SinkState {
    /// Gives the file up: nothing more is written to it.
    pub(crate) fn give_up(&self) {
        self.dead.store(true, Ordering::Relaxed);
    }

    /// The last write error since the last call, named.
    pub(crate) fn take_failure(&self) -> Option<String> {
        self.failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }

    fn failed(&self, e: std::io::Error) -> std::io::Error {
        *self.failure.lock().unwrap_or_else(|p| p.into_inner()) = Some(io_cause(&e));
        e
    }
}

/// The file under a writer.
pub(crate) struct Sink {
    file: File,
    disk_full: Option<DiskFull>,
    state: Arc<SinkState>,
}

impl Sink {
    /// `file`, failing while `disk_full` is on; and what it shares.
    pub(crate) fn new(file: File, disk_full: Option<DiskFull>) -> (Self, Arc<SinkState>) {
        let state = Arc::new(SinkState::default());
        let sink = Self {
            file,
            disk_full,
            state: state.clone(),
        };
        (sink, state)
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.state.dead.load(Ordering::Relaxed) {
            return Ok(buf.len());
        }
        if self.disk_full.as_ref().is_some_and(DiskFull::is_full) {
            return Err(self.state.failed(std::io::ErrorKind::StorageFull.into()));
        }
        self.file.write(buf).map_err(|e| self.state.failed(e))
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.state.dead.load(Ordering::Relaxed) {
            return Ok(());
        }
        self.file.flush().map_err(|e| self.state.failed(e))
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

/// A write error in words that name the cause: a full disk is ENOSPC, a
/// quota EDQUOT, whatever the platform's text says.
pub(crate) fn io_cause(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::StorageFull => {
            format!("no space left on the device (ENOSPC: {e})")
        }
        std::io::ErrorKind::QuotaExceeded => format!("disk quota exceeded (EDQUOT: {e})"),
        _ => e.to_string(),
    }
}
