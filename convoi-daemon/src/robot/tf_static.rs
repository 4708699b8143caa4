//! The sensor mounts from `/tf_static` (`ros.extrinsics = "tf_static"`),
//! read once while the daemon activates.

use super::daemon_errors::ActivateError;
use convoi_core::config::{ImageTransport, PlatformConfig, RosSection};
use convoi_ros::node::{Qos, RosNode};
use std::time::{Duration, Instant};

/// base_frame → lidar_frame (and camera_frame) from `/tf_static`, written
/// into `platform`; an error names the transforms missing after
/// `ros.tf_static_timeout_s`.
pub(super) fn extrinsics_from_tf(
    node: &mut RosNode,
    platform: &mut PlatformConfig,
) -> Result<(), ActivateError> {
    let ros: RosSection = platform.ros.clone();
    let sub = node.subscribe::<convoi_ros::msgs::TfMessage>("/tf_static", Qos::Latched)?;
    let want_camera =
        ros.image_transport != ImageTransport::None && platform.camera.homography.is_none();
    let deadline = Instant::now() + Duration::from_secs_f64(ros.tf_static_timeout_s);
    let (mut lidar, mut camera) = (false, !want_camera);
    while !(lidar && camera) {
        if Instant::now() > deadline {
            return Err(ActivateError::TfStatic(format!(
                "ros.extrinsics = \"tf_static\": no {} on /tf_static within {} s",
                [
                    (!lidar).then(|| format!("{} → {}", ros.base_frame, ros.lidar_frame)),
                    (!camera).then(|| format!("{} → {}", ros.base_frame, ros.camera_frame)),
                ]
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
                .join(" or "),
                ros.tf_static_timeout_s
            )));
        }
        match sub.take() {
            Ok(Some((msg, _))) => {
                for t in msg
                    .transforms
                    .iter()
                    .filter(|t| t.header.frame_id == ros.base_frame)
                {
                    let (pose, z, roll, pitch) = match convoi_ros::convert::transform_pose(t) {
                        Ok(p) => p,
                        Err(e) => {
                            tracing::warn!(child = %convoi_core::quoted::cut(&t.child_frame_id), "/tf_static: transform skipped: {e}");
                            continue;
                        }
                    };
                    if t.child_frame_id == ros.lidar_frame {
                        platform.lidar.x = pose.x;
                        platform.lidar.y = pose.y;
                        platform.lidar.yaw_deg = pose.yaw.to_degrees();
                        lidar = true;
                    } else if want_camera && t.child_frame_id == ros.camera_frame {
                        let c = &mut platform.camera;
                        (c.x, c.y, c.z) = (pose.x, pose.y, z);
                        (c.roll_deg, c.pitch_deg, c.yaw_deg) =
                            (roll.to_degrees(), pitch.to_degrees(), pose.yaw.to_degrees());
                        camera = true;
                    }
                }
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => tracing::warn!("/tf_static: {e:?}"),
        }
    }
    tracing::info!(
        lidar = ?(platform.lidar.x, platform.lidar.y, platform.lidar.yaw_deg),
        "extrinsics from /tf_static"
    );
    Ok(())
}
