//! What can go wrong when starting a live server.

use std::net::SocketAddr;
use thiserror::Error;

/// A live server that could not be started.
#[derive(Debug, Error)]
pub enum LiveError {
    /// The tokio runtime that runs the server's tasks could not be built.
    #[error("cannot build the live server's runtime: {0}")]
    Runtime(#[source] std::io::Error),
    /// The address could not be bound (taken, not local, no permission, …).
    #[error("cannot start the Foxglove WebSocket server on {addr}: {source}")]
    Start {
        /// The address asked for.
        addr: SocketAddr,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
}
