//! `diagnostic_msgs`: the statuses a node reports on `/diagnostics`, which
//! `rqt_robot_monitor` and Foxglove's Diagnostics panel show.

use super::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `diagnostic_msgs/msg/KeyValue`: `string key`, `string value`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value, in words or digits.
    pub value: String,
}

impl KeyValue {
    /// `key` = `value`.
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        Self {
            key: key.into(),
            value: value.to_string(),
        }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: `byte level`, `string name`,
/// `string message`, `string hardware_id`, `KeyValue[] values` (a `byte` is
/// an IDL `octet`: one byte on the wire).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`OK`](Self::OK), [`WARN`](Self::WARN), [`ERROR`](Self::ERROR) or
    /// [`STALE`](Self::STALE).
    pub level: u8,
    /// What is reported on (`convoi: scan`).
    pub name: String,
    /// Its state in a few words.
    pub message: String,
    /// The device or part behind it.
    pub hardware_id: String,
    /// The figures behind the level.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// `byte OK=0`.
    pub const OK: u8 = 0;
    /// `byte WARN=1`.
    pub const WARN: u8 = 1;
    /// `byte ERROR=2`.
    pub const ERROR: u8 = 2;
    /// `byte STALE=3`.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`: `std_msgs/Header header`,
/// `DiagnosticStatus[] status`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the statuses were taken.
    pub header: Header,
    /// One per part reported on.
    pub status: Vec<DiagnosticStatus>,
}
