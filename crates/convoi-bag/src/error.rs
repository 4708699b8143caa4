//! What can go wrong with a bag.

use std::path::PathBuf;
use thiserror::Error;

/// A bag that cannot be written or read.
#[derive(Debug, Error)]
pub enum BagError {
    /// The file system refused.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        message: String,
    },
    /// The MCAP library refused (bad or cut file, …).
    #[error("{}: MCAP: {message}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The library's message.
        message: String,
    },
    /// A message type with no schema here.
    #[error("no ros2msg schema for {0}: convoi records the types of convoi_msgs::msgs")]
    UnknownType(String),
    /// The recorder thread ended abnormally.
    #[error("the recorder thread ended abnormally: {0}")]
    Thread(String),
    /// A write to a topic whose channel was not added.
    #[error("topic {0} has no channel in this bag")]
    UnknownTopic(String),
}

impl BagError {
    /// Whether the file system refused (a full disk, a lost mount, …):
    /// what a new file may get past, unlike a message that does not encode.
    pub fn is_io(&self) -> bool {
        matches!(self, BagError::Io { .. })
    }

    pub(crate) fn mcap(path: &std::path::Path, e: mcap::McapError) -> Self {
        // mcap's text for an I/O error does not say which: the cause's does.
        if let mcap::McapError::Io(e) = &e {
            return BagError::Io {
                path: path.to_path_buf(),
                message: format!("writing: {}", crate::sink::io_cause(e)),
            };
        }
        BagError::Mcap {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
