//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong reading the manifest or fetching a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelsError {
    /// The manifest cannot be read or is not valid.
    #[error("manifest {path}: {message}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A name asked for is not in the manifest.
    #[error("no model named {name:?} in the manifest (it has: {known})")]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The names the manifest has, comma-separated.
        known: String,
    },
    /// The entry has no sha256, and unverified downloads were not allowed.
    #[error(
        "model {name:?} has no sha256 in the manifest, so its download cannot be verified; \
         refusing it (pass --allow-unverified to download it anyway and print its digest, \
         then pin that digest in the manifest)"
    )]
    Unverified {
        /// The entry.
        name: String,
    },
    /// A file or directory operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The request failed (connection, TLS, redirect, body).
    #[error("GET {url}: {message}")]
    Http {
        /// The URL.
        url: String,
        /// Why.
        message: String,
    },
    /// No data arrived for too long.
    #[error("GET {url}: no data for {seconds} s (timed out); run again to resume")]
    Timeout {
        /// The URL.
        url: String,
        /// The idle limit.
        seconds: u64,
    },
    /// The server answered with an error status.
    #[error("GET {url}: HTTP {status}")]
    HttpStatus {
        /// The URL.
        url: String,
        /// The status code.
        status: u16,
    },
    /// The file has another size than the manifest says.
    #[error("{file}: size {actual} bytes, but the manifest says {expected} bytes")]
    SizeMismatch {
        /// The file (or the URL, when the server announced the size).
        file: String,
        /// The manifest's size.
        expected: u64,
        /// The size found.
        actual: u64,
    },
    /// The server sent more bytes than the manifest's size.
    #[error(
        "GET {url}: the server sent more than the manifest's {expected} bytes; the download was deleted"
    )]
    TooLong {
        /// The URL.
        url: String,
        /// The manifest's size.
        expected: u64,
    },
    /// The download ended before the whole file arrived.
    #[error("{file}: the download stopped after {got} of {expected} bytes; run again to resume")]
    Incomplete {
        /// The partial file (kept for resuming).
        file: PathBuf,
        /// Bytes on disk.
        got: u64,
        /// Bytes expected.
        expected: u64,
    },
    /// The sha256 of the downloaded file is not the manifest's.
    #[error("{file}: sha256 mismatch: expected {expected}, got {actual}; the download was deleted")]
    ChecksumMismatch {
        /// The file that was downloaded (now deleted).
        file: PathBuf,
        /// The manifest's digest.
        expected: String,
        /// The digest of the downloaded bytes.
        actual: String,
    },
}
