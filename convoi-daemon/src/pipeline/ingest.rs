//! A ROS message into the pipeline's slots: the one way the inputs are read,
//! whether they come over DDS (`robot::inputs`), from the simulator (which
//! sends what a ROS driver would) or from a recording (`replay`). Each
//! checks the frame `[ros]` names and converts with `convoi_ros::convert`;
//! an [`IngestError`] names what was wrong, with a kind to log once by.

use super::slots::{Goal, InputSlots};
use convoi_core::config::RosSection;
use convoi_core::scan::ScanError;
use convoi_ros::convert::{self, ConvertError};
use convoi_ros::msgs;

/// What kind of input was refused: what "logged once per kind" keys on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IngestErrorKind {
    /// The message does not decode (CDR).
    Decode,
    /// Its frame is not the one `[ros]` names.
    Frame,
    /// Its header stamp is unusable.
    Stamp,
    /// The scan's header or readings are unusable; the field named.
    Scan(&'static str),
    /// A pose, velocity or quaternion is not finite.
    NotFinite,
    /// A position beyond any map.
    OutOfBounds,
    /// An image that cannot be used: encoding, geometry, compression.
    Image,
    /// The previous image is still being decoded (a frame is dropped).
    Busy,
}

/// Why an input was refused: its kind and what was wrong, in words (the
/// field and value, strings from outside cut).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct IngestError {
    /// What kind.
    pub kind: IngestErrorKind,
    /// What was wrong.
    pub message: String,
}

impl IngestError {
    /// A refusal of `kind` saying `message`.
    pub fn new(kind: IngestErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }
}

impl From<ConvertError> for IngestError {
    fn from(e: ConvertError) -> Self {
        let kind = match &e {
            ConvertError::Nanosec(_) => IngestErrorKind::Stamp,
            ConvertError::Frame { .. } => IngestErrorKind::Frame,
            ConvertError::Scan(s) => IngestErrorKind::Scan(scan_field(s)),
            ConvertError::NotFinite(_) => IngestErrorKind::NotFinite,
            ConvertError::OutOfBounds { .. } => IngestErrorKind::OutOfBounds,
            ConvertError::Encoding(_)
            | ConvertError::Endianness(_)
            | ConvertError::Geometry { .. }
            | ConvertError::Format(_)
            | ConvertError::Decode { .. } => IngestErrorKind::Image,
        };
        Self::new(kind, e.to_string())
    }
}

/// The LaserScan field a scan error is about.
fn scan_field(e: &ScanError) -> &'static str {
    match e {
        ScanError::AngleMin(_) => "angle_min",
        ScanError::AngleIncrement(_) => "angle_increment",
        ScanError::RangeMin(_) => "range_min",
        ScanError::RangeMax { .. } => "range_max",
        ScanError::TooManyBeams(_) => "ranges (too many)",
        ScanError::NoReadings => "ranges (empty)",
        ScanError::BeamCount { .. } => "ranges (beam count)",
        ScanError::RangeMaxTooShort { .. } => "range_max (too short)",
        ScanError::MostlyInvalid { .. } => "ranges (mostly invalid)",
    }
}

/// A `sensor_msgs/LaserScan` in `ros.lidar_frame`.
pub fn put_scan(
    slots: &InputSlots,
    ros: &RosSection,
    msg: msgs::LaserScan,
) -> Result<(), IngestError> {
    let (stamp, scan) = convert::scan_from_msg(msg, &ros.lidar_frame)?;
    slots.put_scan(stamp, scan);
    Ok(())
}

/// A `nav_msgs/Odometry` of `ros.base_frame` in `ros.odom_frame`.
pub fn put_odom(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::Odometry,
) -> Result<(), IngestError> {
    let (stamp, odom) = convert::odometry_from_msg(msg, &ros.odom_frame, &ros.base_frame)?;
    slots.put_odom(stamp, odom);
    Ok(())
}

/// Whether a goal's orientation is a heading to turn to at the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalYaw {
    /// Turn to it (Nav2's goal semantics; the robot's default).
    Honour,
    /// A point goal: any heading will do (`goal.ignore_yaw`, and the
    /// simulator's scenarios, whose goals are points).
    Ignore,
}

/// A goal `geometry_msgs/PoseStamped` (odom frame, or base frame relative to
/// the newest odometry); returns the goal when it differs from the one before.
pub fn put_goal(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::PoseStamped,
    yaw: GoalYaw,
) -> Result<Option<Goal>, IngestError> {
    let robot = slots.odom.load().as_deref().map(|o| o.value.pose);
    let (stamp, pose) = convert::goal_pose_from_msg(msg, &ros.odom_frame, &ros.base_frame, robot)?;
    let position = (pose.x, pose.y);
    let yaw = (yaw == GoalYaw::Honour).then_some(pose.yaw);
    let before = slots.goal.load().as_deref().map(|g| g.value);
    let changed = before.is_none_or(|b| b.position != position || b.yaw != yaw);
    let id = match before {
        Some(b) if !changed => b.id,
        _ => slots.new_goal_id(),
    };
    let goal = Goal { position, yaw, id };
    slots.put_goal_pose(stamp, goal);
    Ok(changed.then_some(goal))
}

/// A `sensor_msgs/Image` in `ros.camera_frame`.
pub fn put_image(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::Image,
) -> Result<(), IngestError> {
    convert::expect_frame("header.frame_id", &msg.header.frame_id, &ros.camera_frame)?;
    let stamp = convert::stamp(&msg.header)?;
    let image = convert::image_from_msg(msg)?;
    slots.put_image(stamp, image);
    Ok(())
}

/// A `sensor_msgs/CompressedImage` (JPEG or PNG) in `ros.camera_frame`,
/// decoded (this takes milliseconds: not on a thread that must not wait).
pub fn put_compressed_image(
    slots: &InputSlots,
    ros: &RosSection,
    msg: &msgs::CompressedImage,
) -> Result<(), IngestError> {
    convert::expect_frame("header.frame_id", &msg.header.frame_id, &ros.camera_frame)?;
    let stamp = convert::stamp(&msg.header)?;
    let image = convert::image_from_compressed(msg)?;
    slots.put_image(stamp, image);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_has_a_kind_and_says_what_was_wrong() {
        let slots = InputSlots::default();
        let ros = RosSection::default();
        let mut msg = msgs::LaserScan::default();
        msg.header.frame_id = "laser_upside_down".into();
        let e = put_scan(&slots, &ros, msg).expect_err("the wrong frame is refused");
        assert_eq!(e.kind, IngestErrorKind::Frame);
        assert!(e.message.contains("laser_upside_down"), "{e}");
        // Two scans wrong in different fields are of different kinds.
        let mut msg = msgs::LaserScan::default();
        msg.header.frame_id = ros.lidar_frame.clone();
        msg.angle_increment = 0.0;
        let e = put_scan(&slots, &ros, msg).expect_err("a zero increment is refused");
        assert_eq!(e.kind, IngestErrorKind::Scan("angle_increment"), "{e}");
    }
}
