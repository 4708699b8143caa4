//! What can go wrong when starting a live server.

use std::net::SocketAddr;
use thiserror::Error;

/// A live server that could not be started.
#[derive(Debug, Error)]
pub enum LiveError {
    /// The tokio runtime that runs the server's tasks could not be built.
    #[error("cannot build the live server's runtime: {0}")]
    Runtime(#[source] std::io::Error),
    /// The Foxglove SDK refused to start (the address is taken, not local, …).
    #[error("cannot start the Foxglove WebSocket server on {addr}: {source}")]
    Start {
        /// The address asked for.
        addr: SocketAddr,
        /// What the SDK said.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// The task that starts the server ended without an answer (it panicked).
    #[error("the task starting the Foxglove WebSocket server on {0} ended without an answer")]
    StartAborted(SocketAddr),
}
