//! `rcl_interfaces`: the log record every ROS 2 node publishes on `/rosout`
//! (`ros2 topic echo /rosout`, `rqt_console` and Foxglove's Log panel read it).

use super::builtin::Time;
use serde::{Deserialize, Serialize};

/// `rcl_interfaces/msg/Log`: `builtin_interfaces/Time stamp`, `uint8 level`,
/// `string name`, `string msg`, `string file`, `string function`,
/// `uint32 line`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Log {
    /// When the line was logged (system time, as rcutils stamps it).
    pub stamp: Time,
    /// [`DEBUG`](Self::DEBUG) to [`FATAL`](Self::FATAL).
    pub level: u8,
    /// The logger: the node's name, its namespace before it with dots
    /// (`convoi`, `robot1.convoi`), as rcl names a node's logger.
    pub name: String,
    /// The line.
    pub msg: String,
    /// The source file it was logged in.
    pub file: String,
    /// The function (for convoi: the module path) it was logged in.
    pub function: String,
    /// The line of the source file.
    pub line: u32,
}

impl Log {
    /// `uint8 DEBUG=10`.
    pub const DEBUG: u8 = 10;
    /// `uint8 INFO=20`.
    pub const INFO: u8 = 20;
    /// `uint8 WARN=30`.
    pub const WARN: u8 = 30;
    /// `uint8 ERROR=40`.
    pub const ERROR: u8 = 40;
    /// `uint8 FATAL=50`.
    pub const FATAL: u8 = 50;
}
