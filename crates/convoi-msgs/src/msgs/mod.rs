//! The ROS 2 message types convoi reads and writes, written to the ROS IDL:
//! the fields in the IDL's order with its types, so that serde's CDR
//! encoding (little-endian, after the 4-byte encapsulation header, see
//! [`crate::cdr`]) gives the bytes every ROS 2 middleware puts on the wire.
//! Field names are the IDL's too, so the same structs read the JSON the test
//! peers write.

mod action;
mod builtin;
mod diagnostic;
mod fixed;
mod geometry;
mod nav;
mod nav2;
mod rcl_interfaces;
mod rosgraph;
mod sensor;
mod std_msgs;
mod tf2;

pub use action::{RosAction, action_type_name};
pub use builtin::{Duration, Time};
pub use diagnostic::{DiagnosticArray, DiagnosticStatus, KeyValue};
pub use geometry::{
    Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist,
    TwistStamped, TwistWithCovariance, Vector3,
};
pub use nav::{Odometry, Path};
pub use nav2::{
    FollowPath, FollowPathFeedback, FollowPathGoal, FollowPathResult, NavigateToPose,
    NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult, SpeedLimit,
};
pub use rcl_interfaces::Log;
pub use rosgraph::Clock;
pub use sensor::{CameraInfo, CompressedImage, Image, LaserScan, RegionOfInterest};
pub use std_msgs::{Empty, Header, StringMsg};
pub use tf2::TfMessage;

/// A message type with its ROS name.
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned + 'static {
    /// The package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// The type, e.g. `LaserScan` (an action's messages: `NavigateToPose_Goal`).
    const NAME: &'static str;
    /// Its `.msg` definition (the fields in the IDL's order; nested types
    /// of other packages written `package/Type`, of its own package `Type`).
    const DEFINITION: &'static str;
    /// The interface kind the type is declared in: `msg` for a message,
    /// `action` for the goal, result and feedback of an action (see
    /// [`RosAction`]).
    const INTERFACE: &'static str = "msg";

    /// `sensor_msgs/msg/LaserScan` (`nav2_msgs/action/NavigateToPose_Goal`):
    /// the name `ros2 bag` and MCAP schemas use.
    fn type_name() -> String {
        format!("{}/{}/{}", Self::PACKAGE, Self::INTERFACE, Self::NAME)
    }

    /// `sensor_msgs::msg::dds_::LaserScan_`
    /// (`nav2_msgs::action::dds_::NavigateToPose_Goal_`): the DDS type name.
    fn dds_type_name() -> String {
        format!(
            "{}::{}::dds_::{}_",
            Self::PACKAGE,
            Self::INTERFACE,
            Self::NAME
        )
    }
}

macro_rules! ros_message {
    ($($ty:ty => $pkg:literal / $name:literal : $def:literal),* $(,)?) => {
        $(impl RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const DEFINITION: &'static str = $def;
        })*

        /// The `.msg` definition of `package/msg/Name` or `package/Name`, for
        /// every type here.
        pub fn definition(type_name: &str) -> Option<&'static str> {
            let (pkg, name) = type_name.split_once('/')?;
            let name = name.strip_prefix("msg/").unwrap_or(name);
            match (pkg, name) {
                $(($pkg, $name) => Some($def),)*
                _ => None,
            }
        }

        /// `package/msg/Name` of every type here.
        pub fn type_names() -> Vec<String> {
            vec![$(<$ty as RosMessage>::type_name()),*]
        }
    };
}

ros_message!(
    Time => "builtin_interfaces" / "Time" : "int32 sec\nuint32 nanosec",
    Header => "std_msgs" / "Header" : "builtin_interfaces/Time stamp\nstring frame_id",
    StringMsg => "std_msgs" / "String" : "string data",
    Vector3 => "geometry_msgs" / "Vector3" : "float64 x\nfloat64 y\nfloat64 z",
    Point => "geometry_msgs" / "Point" : "float64 x\nfloat64 y\nfloat64 z",
    Quaternion => "geometry_msgs" / "Quaternion" : "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    Pose => "geometry_msgs" / "Pose" : "Point position\nQuaternion orientation",
    PoseStamped => "geometry_msgs" / "PoseStamped" : "std_msgs/Header header\nPose pose",
    PoseWithCovariance => "geometry_msgs" / "PoseWithCovariance" : "Pose pose\nfloat64[36] covariance",
    Twist => "geometry_msgs" / "Twist" : "Vector3 linear\nVector3 angular",
    TwistStamped => "geometry_msgs" / "TwistStamped" : "std_msgs/Header header\nTwist twist",
    TwistWithCovariance => "geometry_msgs" / "TwistWithCovariance" : "Twist twist\nfloat64[36] covariance",
    Transform => "geometry_msgs" / "Transform" : "Vector3 translation\nQuaternion rotation",
    TransformStamped => "geometry_msgs" / "TransformStamped" : "std_msgs/Header header\nstring child_frame_id\nTransform transform",
    LaserScan => "sensor_msgs" / "LaserScan" : "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities",
    Image => "sensor_msgs" / "Image" : "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data",
    CompressedImage => "sensor_msgs" / "CompressedImage" : "std_msgs/Header header\nstring format\nuint8[] data",
    RegionOfInterest => "sensor_msgs" / "RegionOfInterest" : "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify",
    CameraInfo => "sensor_msgs" / "CameraInfo" : "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi",
    Odometry => "nav_msgs" / "Odometry" : "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist",
    Path => "nav_msgs" / "Path" : "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    TfMessage => "tf2_msgs" / "TFMessage" : "geometry_msgs/TransformStamped[] transforms",
    Clock => "rosgraph_msgs" / "Clock" : "builtin_interfaces/Time clock",
    Duration => "builtin_interfaces" / "Duration" : "int32 sec\nuint32 nanosec",
    Empty => "std_msgs" / "Empty" : "",
    SpeedLimit => "nav2_msgs" / "SpeedLimit" : "std_msgs/Header header\nbool percentage\nfloat64 speed_limit",
    KeyValue => "diagnostic_msgs" / "KeyValue" : "string key\nstring value",
    DiagnosticStatus => "diagnostic_msgs" / "DiagnosticStatus" : "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values",
    DiagnosticArray => "diagnostic_msgs" / "DiagnosticArray" : "std_msgs/Header header\nDiagnosticStatus[] status",
    Log => "rcl_interfaces" / "Log" : "uint8 DEBUG=10\nuint8 INFO=20\nuint8 WARN=30\nuint8 ERROR=40\nuint8 FATAL=50\nbuiltin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line",
);
