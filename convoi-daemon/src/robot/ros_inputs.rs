//! A ROS message into the pipeline's slots: the one way the inputs are read,
//! whether they come over DDS ([`super::inputs`]) or from a recording
//! ([`crate::replay`]). Each checks the frame `[ros]` names and converts with
//! `convoi_ros::convert`; an error names what was wrong.

use crate::pipeline::slots::InputSlots;
use convoi_core::config::RosSection;
use convoi_ros::{convert, msgs};

/// A `sensor_msgs/LaserScan` in `ros.lidar_frame`.
pub fn put_scan(slots: &InputSlots, ros: &RosSection, msg: msgs::LaserScan) -> Result<(), String> {
    let (stamp, scan) = convert::scan_from_msg(msg, &ros.lidar_frame).map_err(|e| e.to_string())?;
    slots.put_scan(stamp, scan);
    Ok(())
}

/// A `nav_msgs/Odometry` of `ros.base_frame` in `ros.odom_frame`.
pub fn put_odom(slots: &InputSlots, ros: &RosSection, msg: &msgs::Odometry) -> Result<(), String> {
    let (stamp, odom) = convert::odometry_from_msg(msg, &ros.odom_frame, &ros.base_frame)
        .map_err(|e| e.to_string())?;
    slots.put_odom(stamp, odom);
    Ok(())
}

/// A goal `geometry_msgs/PoseStamped` (odom frame, or base frame relative to
/// the newest odometry); returns the goal when it differs from the one before.
pub fn put_goal(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::PoseStamped,
) -> Result<Option<(f64, f64)>, String> {
    let robot = slots.odom.load().as_deref().map(|o| o.value.pose);
    let (stamp, goal) = convert::goal_from_msg(msg, &ros.odom_frame, &ros.base_frame, robot)
        .map_err(|e| e.to_string())?;
    let changed = slots.goal.load().as_deref().map(|g| g.value) != Some(goal);
    slots.put_goal(stamp, goal);
    Ok(changed.then_some(goal))
}

/// A `sensor_msgs/Image` in `ros.camera_frame`.
pub fn put_image(slots: &InputSlots, ros: &RosSection, msg: &msgs::Image) -> Result<(), String> {
    convert::expect_frame("header.frame_id", &msg.header.frame_id, &ros.camera_frame)
        .map_err(|e| e.to_string())?;
    let stamp = convert::stamp(&msg.header).map_err(|e| e.to_string())?;
    let image = convert::image_from_msg(msg).map_err(|e| e.to_string())?;
    slots.put_image(stamp, image);
    Ok(())
}

/// A `sensor_msgs/CompressedImage` (JPEG or PNG) in `ros.camera_frame`,
/// decoded (this takes milliseconds: not on a thread that must not wait).
pub fn put_compressed_image(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::CompressedImage,
) -> Result<(), String> {
    convert::expect_frame("header.frame_id", &msg.header.frame_id, &ros.camera_frame)
        .map_err(|e| e.to_string())?;
    let stamp = convert::stamp(&msg.header).map_err(|e| e.to_string())?;
    let image = convert::image_from_compressed(msg).map_err(|e| e.to_string())?;
    slots.put_image(stamp, image);
    Ok(())
}
