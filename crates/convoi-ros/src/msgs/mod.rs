//! The ROS 2 message types convoi reads and writes, written to the ROS IDL:
//! the fields in the IDL's order with its types, so that serde's CDR
//! encoding (little-endian, after the 4-byte encapsulation header, see
//! [`crate::cdr`]) gives the bytes every ROS 2 middleware puts on the wire.
//! Field names are the IDL's too, so the same structs read the JSON the test
//! peers write.

mod builtin;
mod fixed;
mod geometry;
mod nav;
mod sensor;
mod std_msgs;
mod tf2;

pub use builtin::Time;
pub use geometry::{
    Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist,
    TwistStamped, TwistWithCovariance, Vector3,
};
pub use nav::{Odometry, Path};
pub use sensor::{CameraInfo, CompressedImage, Image, LaserScan, RegionOfInterest};
pub use std_msgs::{Header, StringMsg};
pub use tf2::TfMessage;

/// A message type with its ROS name.
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned + 'static {
    /// The package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// The type, e.g. `LaserScan`.
    const NAME: &'static str;

    /// `sensor_msgs/msg/LaserScan`: the name `ros2 bag` and MCAP schemas use.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// `sensor_msgs::msg::dds_::LaserScan_`: the DDS type name.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($($ty:ty => $pkg:literal / $name:literal),* $(,)?) => {
        $(impl RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        })*
    };
}

ros_message!(
    Time => "builtin_interfaces" / "Time",
    Header => "std_msgs" / "Header",
    StringMsg => "std_msgs" / "String",
    Vector3 => "geometry_msgs" / "Vector3",
    Point => "geometry_msgs" / "Point",
    Quaternion => "geometry_msgs" / "Quaternion",
    Pose => "geometry_msgs" / "Pose",
    PoseStamped => "geometry_msgs" / "PoseStamped",
    PoseWithCovariance => "geometry_msgs" / "PoseWithCovariance",
    Twist => "geometry_msgs" / "Twist",
    TwistStamped => "geometry_msgs" / "TwistStamped",
    TwistWithCovariance => "geometry_msgs" / "TwistWithCovariance",
    Transform => "geometry_msgs" / "Transform",
    TransformStamped => "geometry_msgs" / "TransformStamped",
    LaserScan => "sensor_msgs" / "LaserScan",
    Image => "sensor_msgs" / "Image",
    CompressedImage => "sensor_msgs" / "CompressedImage",
    RegionOfInterest => "sensor_msgs" / "RegionOfInterest",
    CameraInfo => "sensor_msgs" / "CameraInfo",
    Odometry => "nav_msgs" / "Odometry",
    Path => "nav_msgs" / "Path",
    TfMessage => "tf2_msgs" / "TFMessage",
);
