//! `nav_msgs`: odometry and paths.

use super::geometry::{PoseStamped, PoseWithCovariance, TwistWithCovariance};
use super::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `nav_msgs/msg/Odometry`: pose in `header.frame_id`, twist in `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the odom frame.
    pub header: Header,
    /// The body frame (base_link).
    pub child_frame_id: String,
    /// Pose of the body in the odom frame.
    pub pose: PoseWithCovariance,
    /// Velocity of the body in its own frame.
    pub twist: TwistWithCovariance,
}

/// `nav_msgs/msg/Path`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Path {
    /// Stamp and frame of the path.
    pub header: Header,
    /// The waypoints.
    pub poses: Vec<PoseStamped>,
}
