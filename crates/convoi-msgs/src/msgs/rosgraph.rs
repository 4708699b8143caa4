//! `rosgraph_msgs`: the ROS graph's own messages (`/clock`).

use super::builtin::Time;
use serde::{Deserialize, Serialize};

/// `rosgraph_msgs/msg/Clock`: `builtin_interfaces/Time clock`, the sim time
/// a simulator or `ros2 bag play` publishes on `/clock` (nodes with
/// `use_sim_time` take it as their ROS time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The current sim time.
    pub clock: Time,
}
