//! What the reader reads from: an open regular file, read at offsets and
//! never held whole, or bytes already in memory (the fuzz target). Also
//! where a bag path is checked: a regular file or a rosbag2 directory, and
//! nothing else (`/dev/zero`, a FIFO, a socket are refused before they are
//! opened, so reading neither runs out of memory nor waits for a writer).

use crate::error::BagError;
use std::fs::File;
use std::os::unix::fs::{FileExt, FileTypeExt};
use std::path::{Path, PathBuf};

/// Bytes to read records from, up to `len`.
pub(crate) struct Source<'a> {
    input: Input<'a>,
    len: u64,
}

enum Input<'a> {
    File(&'a File),
    Bytes(&'a [u8]),
}

impl<'a> Source<'a> {
    /// The whole of `file`, of `len` bytes.
    pub(crate) fn file(file: &'a File, len: u64) -> Self {
        Self {
            input: Input::File(file),
            len,
        }
    }

    /// The whole of `bytes`.
    pub(crate) fn bytes(bytes: &'a [u8]) -> Self {
        Self {
            input: Input::Bytes(bytes),
            len: bytes.len() as u64,
        }
    }

    /// Its length, bytes.
    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// The first `at` bytes of it.
    pub(crate) fn cut(&self, at: u64) -> Source<'a> {
        Source {
            input: match self.input {
                Input::File(f) => Input::File(f),
                Input::Bytes(b) => Input::Bytes(b),
            },
            len: self.len.min(at),
        }
    }

    /// Fills `buf` from byte `pos`; the caller keeps `pos + buf.len()`
    /// within [`Source::len`].
    pub(crate) fn read_exact_at(&self, pos: u64, buf: &mut [u8]) -> std::io::Result<()> {
        match self.input {
            Input::File(f) => f.read_exact_at(buf, pos),
            Input::Bytes(b) => {
                let at = usize::try_from(pos).unwrap_or(usize::MAX);
                let src = at
                    .checked_add(buf.len())
                    .and_then(|end| b.get(at..end))
                    .ok_or(std::io::ErrorKind::UnexpectedEof)?;
                buf.copy_from_slice(src);
                Ok(())
            }
        }
    }

    /// Up to `n` bytes from `pos` (fewer where the source ends first).
    pub(crate) fn get(&self, pos: u64, n: u64) -> std::io::Result<Vec<u8>> {
        let n = n.min(self.len.saturating_sub(pos));
        let mut buf = vec![0; usize::try_from(n).unwrap_or(0)];
        self.read_exact_at(pos, &mut buf)?;
        Ok(buf)
    }
}

/// The `.mcap` file of `path` (itself, or the only one in a rosbag2
/// directory), open, and its length; anything but a regular file is
/// refused by name.
pub(crate) fn open(path: &Path) -> Result<(PathBuf, File, u64), BagError> {
    let io = |p: &Path, e: std::io::Error| BagError::Io {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    let meta = std::fs::metadata(path).map_err(|e| io(path, e))?;
    let file = if meta.is_dir() {
        resolve_dir(path)?
    } else {
        path.to_path_buf()
    };
    let not_regular = |kind: std::fs::FileType| BagError::Io {
        path: file.clone(),
        message: format!(
            "{}, not a regular file: a bag is an MCAP file or a rosbag2 directory holding one",
            describe(kind)
        ),
    };
    let meta = std::fs::metadata(&file).map_err(|e| io(&file, e))?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let f = File::open(&file).map_err(|e| io(&file, e))?;
    // Checked again on what was opened: the path may have been replaced.
    let meta = f.metadata().map_err(|e| io(&file, e))?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    Ok((file, f, meta.len()))
}

/// What kind of file `kind` is, in words.
fn describe(kind: std::fs::FileType) -> &'static str {
    if kind.is_fifo() {
        "a FIFO (named pipe)"
    } else if kind.is_char_device() {
        "a character device"
    } else if kind.is_block_device() {
        "a block device"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_dir() {
        "a directory"
    } else {
        "not a file"
    }
}

/// The only `.mcap` file of the rosbag2 directory `path`.
fn resolve_dir(path: &Path) -> Result<PathBuf, BagError> {
    let io = |e: std::io::Error| BagError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.len() {
        1 => Ok(files.remove(0)),
        0 => Err(BagError::Io {
            path: path.to_path_buf(),
            message: "a directory without an .mcap file (is it a rosbag2 bag in the sqlite3 format? convoi reads MCAP: `ros2 bag record -s mcap`)".into(),
        }),
        n => Err(BagError::Io {
            path: path.to_path_buf(),
            message: format!("{n} .mcap files (a split bag): give one file"),
        }),
    }
}
