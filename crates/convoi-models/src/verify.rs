//! Sizes and sha256 digests of files on disk, and the state of a manifest entry in a directory.

use crate::error::ModelsError;
use crate::manifest::ModelEntry;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// The size of `path` in bytes.
pub fn file_len(path: &Path) -> Result<u64, ModelsError> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|source| ModelsError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// Lower-case hex of `bytes`.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The sha256 of `bytes` (lower-case hex).
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The sha256 of the file at `path` (lower-case hex), read in 1 MiB pieces.
pub fn sha256_file(path: &Path) -> Result<String, ModelsError> {
    let io = |source| ModelsError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buffer).map_err(io)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// What is on disk for one entry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileState {
    /// Neither the file nor a partial download.
    Missing,
    /// Only a partial download (`NAME.onnx.part`) of this many bytes.
    Partial {
        /// Bytes so far.
        bytes: u64,
    },
    /// The file, with the manifest's size and sha256.
    Verified,
    /// The file, but the manifest has no sha256 to check it against.
    Unverifiable {
        /// Its sha256, to pin in the manifest.
        sha256: String,
    },
    /// The file, with another size than the manifest's.
    WrongSize {
        /// Its size.
        bytes: u64,
    },
    /// The file, with another sha256 than the manifest's.
    WrongChecksum {
        /// Its sha256.
        sha256: String,
    },
}

impl std::fmt::Display for FileState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FileState::Missing => write!(f, "missing"),
            FileState::Partial { bytes } => write!(f, "partial ({bytes} bytes; fetch resumes it)"),
            FileState::Verified => write!(f, "present, verified"),
            FileState::Unverifiable { sha256 } => {
                write!(
                    f,
                    "present, unverified (no sha256 in the manifest; it is {sha256})"
                )
            }
            FileState::WrongSize { bytes } => write!(f, "present, WRONG SIZE ({bytes} bytes)"),
            FileState::WrongChecksum { sha256 } => write!(f, "present, WRONG SHA256 ({sha256})"),
        }
    }
}

/// The state of `entry` in `dir` (hashes the file if it is there and has the right size).
pub fn file_state(entry: &ModelEntry, dir: &Path) -> Result<FileState, ModelsError> {
    let path = entry.path_in(dir);
    if !path.is_file() {
        let part = entry.part_path_in(dir);
        return Ok(if part.is_file() {
            FileState::Partial {
                bytes: file_len(&part)?,
            }
        } else {
            FileState::Missing
        });
    }
    let bytes = file_len(&path)?;
    if entry.size.is_some_and(|s| s != bytes) {
        return Ok(FileState::WrongSize { bytes });
    }
    let sha256 = sha256_file(&path)?;
    Ok(match &entry.sha256 {
        None => FileState::Unverifiable { sha256 },
        Some(expected) if *expected == sha256 => FileState::Verified,
        Some(_) => FileState::WrongChecksum { sha256 },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_digest() {
        // sha256("abc"), FIPS 180-2 appendix B.1.
        assert_eq!(
            sha256_bytes(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
