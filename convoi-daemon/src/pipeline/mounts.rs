//! Where the lidar and the camera sit on the robot, as the `/tf_static`
//! message a ROS 2 robot publishes (base_link → laser, base_link → camera,
//! the frames of `[ros]`): `convoi sim serve` publishes it, and recordings
//! hold it so that a viewer can place the scan and the images.

use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_core::time::Stamp;
use convoi_ros::convert;
use convoi_ros::msgs::{self, TfMessage, TransformStamped};

/// Height drawn for the lidar: the platform file gives its planar pose only.
const LIDAR_HEIGHT: f64 = 0.3;

fn transform(stamp: Stamp, parent: &str, child: &str, pose: Pose2, z: f64) -> TransformStamped {
    TransformStamped {
        header: convert::header(stamp, parent),
        child_frame_id: child.to_string(),
        transform: msgs::Transform {
            translation: msgs::Vector3 {
                x: pose.x,
                y: pose.y,
                z,
            },
            rotation: convert::pose3(pose).orientation,
        },
    }
}

/// The mounts of `platform` at `stamp` (planar: x, y and yaw; the camera at its height).
pub fn mount_transforms(platform: &PlatformConfig, stamp: Stamp) -> TfMessage {
    let (ros, lidar, cam) = (&platform.ros, &platform.lidar, &platform.camera);
    TfMessage {
        transforms: vec![
            transform(
                stamp,
                &ros.base_frame,
                &ros.lidar_frame,
                Pose2::new(lidar.x, lidar.y, lidar.yaw_deg.to_radians()),
                LIDAR_HEIGHT,
            ),
            transform(
                stamp,
                &ros.base_frame,
                &ros.camera_frame,
                Pose2::new(cam.x, cam.y, cam.yaw_deg.to_radians()),
                cam.z,
            ),
        ],
    }
}
