//! Why a step of the daemon's lifecycle failed (see
//! [`daemon`](super::daemon)): [`ConfigureError`] before DDS opens (exit
//! 78), [`ActivateError`] while the daemon starts (exit 1), [`StatsError`]
//! when the timing figures cannot be written at the end.

use convoi_ros::node::NodeError;
use std::net::SocketAddr;
use std::path::PathBuf;

/// Why configuring failed (before DDS was opened: a configuration error).
#[derive(Debug, thiserror::Error)]
pub enum ConfigureError {
    /// `ROS_DOMAIN_ID` or `ros.domain_id` is not a domain.
    #[error(transparent)]
    Domain(#[from] NodeError),
    /// `ros.interfaces` holds something that is not an address.
    #[error("{0}")]
    Interfaces(String),
    /// `ros.interfaces` names addresses this host does not have.
    #[error("{0}")]
    NotOnHost(String),
    /// The recording directory cannot be recorded into.
    #[error("{0}")]
    RecordDirectory(String),
    /// `vlm.required = true`, and no VLM is usable (why: the text).
    #[error("vlm.required = true, but {0}")]
    VlmRequired(String),
    /// The camera model has no usable ground homography.
    #[error("[camera]: {0}")]
    Camera(convoi_core::camera::HomographyError),
    /// The live view's port cannot be bound.
    #[error("[live] listen = {addr}")]
    Live {
        /// The address in `[live] listen`.
        addr: SocketAddr,
        /// Why not.
        source: convoi_live::LiveError,
    },
}

/// Why activating failed (DDS may be open; exit 1, which systemd restarts).
#[derive(Debug, thiserror::Error)]
pub enum ActivateError {
    /// `NOTIFY_SOCKET` names no socket that can be used.
    #[error("NOTIFY_SOCKET")]
    NotifySocket(#[source] std::io::Error),
    /// The tokio runtime did not start.
    #[error("cannot start the async runtime")]
    Runtime(#[source] std::io::Error),
    /// The DDS node, a subscription or a publisher.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// `/tf_static` did not give the mounts in time.
    #[error("{0}")]
    TfStatic(String),
    /// The recording's first file.
    #[error("cannot record into {}", dir.display())]
    Recording {
        /// The recording directory.
        dir: PathBuf,
        /// Why not.
        source: convoi_bag::BagError,
    },
    /// The recorder thread.
    #[error(transparent)]
    Recorder(std::io::Error),
    /// The signal handlers.
    #[error("signal handlers")]
    Signals(#[source] std::io::Error),
    /// The control thread did not start.
    #[error("cannot start the control thread")]
    ControlThread(#[source] std::io::Error),
    /// `realtime.required = true`, and the kernel refused.
    #[error(
        "realtime.required = true, but SCHED_FIFO or the memory lock was not granted (see the log line above)"
    )]
    RealtimeRequired,
    /// The watchdog thread did not start.
    #[error(transparent)]
    Watchdog(std::io::Error),
    /// The reference task's camera model.
    #[error("[camera]: {0}")]
    Camera(convoi_core::camera::HomographyError),
    /// The reference loop's thread did not start.
    #[error(transparent)]
    ReferenceLoop(std::io::Error),
}

/// Why the timing figures (`--stats-out`) could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// They did not serialize.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// The file could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The `--stats-out` file.
        path: PathBuf,
        /// Why not.
        source: std::io::Error,
    },
}
