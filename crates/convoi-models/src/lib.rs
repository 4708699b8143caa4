//! Model downloads for convoi: the `models/models.toml` manifest (name, role,
//! URL, size, sha256), HTTP downloads that resume with a Range request or
//! restart cleanly, and size + sha256 verification before a file is put in
//! place. Progress is reported through the [`Progress`] trait, so this crate
//! draws nothing itself.
#![forbid(unsafe_code)]

pub mod error;
pub mod fetch;
pub mod manifest;
mod tls;
pub mod verify;

pub use error::ModelsError;
pub use fetch::{FetchOptions, Fetched, Fetcher, NoProgress, Obtained, Progress};
pub use manifest::{Manifest, ModelEntry, Role};
pub use verify::{FileState, file_state, sha256_bytes, sha256_file};
