//! `std_msgs`: the header, the string message and the empty one.

use super::builtin::Time;
use serde::{Deserialize, Serialize};

/// `std_msgs/msg/Header`: `builtin_interfaces/Time stamp`, `string frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was measured.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `std_msgs/msg/String`: `string data`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

/// `std_msgs/msg/Empty`: no fields. The IDL gives an empty struct one member,
/// `uint8 structure_needs_at_least_one_member` (always 0), and that byte is
/// what every ROS 2 middleware puts on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Empty {
    /// The IDL's placeholder member; 0 (absent in JSON, as rclpy hides it).
    #[serde(default)]
    pub structure_needs_at_least_one_member: u8,
}
