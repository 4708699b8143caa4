//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `convoi-clip`.
#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    /// The BPE vocabulary could not be read.
    #[error("tokenizer vocabulary: {0}")]
    Vocabulary(String),
    /// An image could not be read or decoded.
    #[error("image {path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// Why.
        source: image::ImageError,
    },
    /// An image with a zero side.
    #[error("image is empty ({width}×{height})")]
    EmptyImage {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A `.npy` file this crate cannot read.
    #[error("npy: {0}")]
    Npy(String),
    /// No ONNX Runtime library was found, or it could not be loaded.
    #[error("ONNX Runtime: {0}")]
    Runtime(String),
    /// A model could not be loaded or run, or has an unexpected layout.
    #[error("model {model}: {message}")]
    Model {
        /// Which model (path or role).
        model: String,
        /// Why.
        message: String,
    },
    /// Classification needs at least one prompt.
    #[error("no prompts to classify against")]
    NoPrompts,
}
