//! `nav2_msgs` (Nav2 Jazzy): the two actions convoi serves,
//! `NavigateToPose` (bt_navigator's) and `FollowPath` (controller_server's),
//! and the speed filter's `SpeedLimit`. Fields in the order and with the
//! types of navigation2's jazzy `.action`/`.msg` files (copies in
//! tests/ros/interfaces/nav2_msgs/); the error codes are the results'
//! associated consts, as the IDL's constants.

use super::action::ros_action;
use super::builtin::Duration;
use super::geometry::PoseStamped;
use super::nav::Path;
use super::std_msgs::{Empty, Header};
use serde::{Deserialize, Serialize};

/// `nav2_msgs/msg/SpeedLimit`: a speed limit for the controller (the speed
/// filter publishes it on `speed_limit`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SpeedLimit {
    /// Stamp and frame.
    pub header: Header,
    /// `speed_limit` is a percentage of the robot's maximum speed (true) or
    /// in m/s (false).
    pub percentage: bool,
    /// The maximum allowed speed; 0 for no limit.
    pub speed_limit: f64,
}

/// The action `nav2_msgs/action/NavigateToPose`: drive to one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavigateToPose;

/// `nav2_msgs/action/NavigateToPose_Goal`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavigateToPoseGoal {
    /// Where to go (in `pose.header.frame_id`).
    pub pose: PoseStamped,
    /// The behaviour tree to navigate with (a file or an ID); empty for the default.
    pub behavior_tree: String,
}

/// `nav2_msgs/action/NavigateToPose_Result`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct NavigateToPoseResult {
    /// [`Self::NONE`] or a code of the navigator's.
    pub error_code: u16,
    /// Why, when `error_code` is not [`Self::NONE`].
    pub error_msg: String,
}

impl NavigateToPoseResult {
    /// No error (the only constant Jazzy's NavigateToPose.action has).
    pub const NONE: u16 = 0;
}

/// `nav2_msgs/action/NavigateToPose_Feedback`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavigateToPoseFeedback {
    /// The robot's pose now.
    pub current_pose: PoseStamped,
    /// Since the goal was accepted.
    pub navigation_time: Duration,
    /// The estimate of what is left.
    pub estimated_time_remaining: Duration,
    /// Recoveries so far.
    pub number_of_recoveries: i16,
    /// Along the path, metres.
    pub distance_remaining: f32,
}

/// The action `nav2_msgs/action/FollowPath`: track a given path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FollowPath;

/// `nav2_msgs/action/FollowPath_Goal`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FollowPathGoal {
    /// The path to follow.
    pub path: Path,
    /// The controller plugin to use; empty for the default.
    pub controller_id: String,
    /// The goal checker plugin; empty for the default.
    pub goal_checker_id: String,
    /// The progress checker plugin; empty for the default.
    pub progress_checker_id: String,
}

/// `nav2_msgs/action/FollowPath_Result`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FollowPathResult {
    /// The IDL's (empty) result.
    pub result: Empty,
    /// [`Self::NONE`] or one of the error codes below.
    pub error_code: u16,
    /// Why, when `error_code` is not [`Self::NONE`].
    pub error_msg: String,
}

impl FollowPathResult {
    /// No error.
    pub const NONE: u16 = 0;
    /// An error of no other kind.
    pub const UNKNOWN: u16 = 100;
    /// `controller_id` names no controller.
    pub const INVALID_CONTROLLER: u16 = 101;
    /// A transform was not available.
    pub const TF_ERROR: u16 = 102;
    /// The path is empty or unusable.
    pub const INVALID_PATH: u16 = 103;
    /// The controller gave up waiting.
    pub const PATIENCE_EXCEEDED: u16 = 104;
    /// The progress checker saw no progress.
    pub const FAILED_TO_MAKE_PROGRESS: u16 = 105;
    /// The controller found no valid command.
    pub const NO_VALID_CONTROL: u16 = 106;
    /// The controller took too long.
    pub const CONTROLLER_TIMED_OUT: u16 = 107;
    /// Every error code, in the IDL's order.
    pub const ERROR_CODES: [u16; 9] = [
        Self::NONE,
        Self::UNKNOWN,
        Self::INVALID_CONTROLLER,
        Self::TF_ERROR,
        Self::INVALID_PATH,
        Self::PATIENCE_EXCEEDED,
        Self::FAILED_TO_MAKE_PROGRESS,
        Self::NO_VALID_CONTROL,
        Self::CONTROLLER_TIMED_OUT,
    ];
}

/// `nav2_msgs/action/FollowPath_Feedback`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FollowPathFeedback {
    /// Along the path to its end, metres.
    pub distance_to_goal: f32,
    /// The robot's speed, m/s.
    pub speed: f32,
}

ros_action!(NavigateToPose => "nav2_msgs" / "NavigateToPose" {
    goal: NavigateToPoseGoal = "geometry_msgs/PoseStamped pose\nstring behavior_tree",
    result: NavigateToPoseResult = "uint16 NONE=0\nuint16 error_code\nstring error_msg",
    feedback: NavigateToPoseFeedback = "geometry_msgs/PoseStamped current_pose\nbuiltin_interfaces/Duration navigation_time\nbuiltin_interfaces/Duration estimated_time_remaining\nint16 number_of_recoveries\nfloat32 distance_remaining",
});

ros_action!(FollowPath => "nav2_msgs" / "FollowPath" {
    goal: FollowPathGoal = "nav_msgs/Path path\nstring controller_id\nstring goal_checker_id\nstring progress_checker_id",
    result: FollowPathResult = "uint16 NONE=0\nuint16 UNKNOWN=100\nuint16 INVALID_CONTROLLER=101\nuint16 TF_ERROR=102\nuint16 INVALID_PATH=103\nuint16 PATIENCE_EXCEEDED=104\nuint16 FAILED_TO_MAKE_PROGRESS=105\nuint16 NO_VALID_CONTROL=106\nuint16 CONTROLLER_TIMED_OUT=107\nstd_msgs/Empty result\nuint16 error_code\nstring error_msg",
    feedback: FollowPathFeedback = "float32 distance_to_goal\nfloat32 speed",
});
