//! Sensor frames from the transform tree: with `ros.lidar_frame = ""` (or
//! `ros.camera_frame = ""`) the sensor's frame is the one its messages are
//! stamped with (a TurtleBot3's `base_scan`), and its mount is
//! `base_frame → frame` from `/tf_static` or `/tf`, as tf2 would give it.
//! When no transform comes, the `[lidar]` / `[camera]` mount of the config
//! is the fallback, said in the log. Read once while the daemon activates.

use super::daemon_errors::ActivateError;
use super::tf_listener::SharedTf;
use convoi_core::config::{ImageTransport, PlatformConfig};
use convoi_core::tf::TimeQuery;
use convoi_ros::msgs::{self, Header, RosMessage};
use convoi_ros::node::{Qos, RosNode};
use nalgebra::Isometry3;
use std::sync::PoisonError;
use std::time::{Duration, Instant};

/// The frame of the first message on `topic`, waited for until `deadline`.
fn first_frame<M: RosMessage>(
    node: &mut RosNode,
    topic: &str,
    deadline: Instant,
    header: fn(&M) -> &Header,
) -> Result<Option<String>, ActivateError> {
    let sub = node.subscribe::<M>(topic, Qos::SensorData)?;
    while Instant::now() < deadline {
        match sub.take() {
            Ok(Some((msg, _))) if !header(&msg).frame_id.is_empty() => {
                return Ok(Some(header(&msg).frame_id.clone()));
            }
            Ok(_) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => {
                tracing::warn!(topic, "{}: {e:?}", M::type_name());
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
    Ok(None)
}

/// `base_frame_T_frame` from the tree, waited for until `deadline`.
fn mount(tf: &SharedTf, base: &str, frame: &str, deadline: Instant) -> Option<Isometry3<f64>> {
    loop {
        let found = tf
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .lookup(base, frame, TimeQuery::Latest)
            .ok()
            .map(|(iso, _)| iso);
        if found.is_some() || Instant::now() >= deadline {
            return found;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Fills in an empty `ros.lidar_frame` / `ros.camera_frame` from the first
/// message of the sensor and its mount from `tf`; an error when no message
/// comes within `ros.tf_static_timeout_s`.
pub(super) fn frames_from_tf(
    node: &mut RosNode,
    platform: &mut PlatformConfig,
    tf: &SharedTf,
) -> Result<(), ActivateError> {
    let timeout = Duration::from_secs_f64(platform.ros.tf_static_timeout_s);
    let base = platform.ros.base_frame.clone();
    if platform.ros.lidar_frame.is_empty() {
        let topic = platform.ros.scan_topic.clone();
        let deadline = Instant::now() + timeout;
        let frame = first_frame::<msgs::LaserScan>(node, &topic, deadline, |m| &m.header)?
            .ok_or_else(|| {
                ActivateError::TfStatic(format!(
                    "ros.lidar_frame = \"\": no scan on {topic} within {} s to learn the lidar's frame from",
                    timeout.as_secs_f64()
                ))
            })?;
        match mount(tf, &base, &frame, deadline) {
            Some(iso) => {
                let p = convoi_core::tf::planar(&iso);
                let l = &mut platform.lidar;
                (l.x, l.y, l.yaw_deg) = (p.x, p.y, p.yaw.to_degrees());
                tracing::info!(
                    frame,
                    "lidar frame {frame:?} from its scans, its mount {base} → {frame} from TF: ({:.3}, {:.3}) m, {:.1}°",
                    p.x,
                    p.y,
                    p.yaw.to_degrees()
                );
            }
            None => tracing::warn!(
                frame,
                "lidar frame {frame:?} from its scans, but no transform {base} → {frame} in TF within {} s: the [lidar] mount of the config is used",
                timeout.as_secs_f64()
            ),
        }
        platform.ros.lidar_frame = frame;
    }
    if platform.ros.camera_frame.is_empty() && platform.ros.image_transport != ImageTransport::None
    {
        let deadline = Instant::now() + timeout;
        let frame = match platform.ros.image_transport {
            ImageTransport::Compressed => first_frame::<msgs::CompressedImage>(
                node,
                &platform.ros.compressed_image_topic(),
                deadline,
                |m| &m.header,
            )?,
            _ => first_frame::<msgs::Image>(node, &platform.ros.image_topic, deadline, |m| &m.header)?,
        }
        .ok_or_else(|| {
            ActivateError::TfStatic(format!(
                "ros.camera_frame = \"\": no image on {} within {} s to learn the camera's frame from",
                platform.ros.image_topic,
                timeout.as_secs_f64()
            ))
        })?;
        match mount(tf, &base, &frame, deadline) {
            Some(iso) if platform.camera.homography.is_none() => {
                let (roll, pitch, yaw) = iso.rotation.euler_angles();
                let t = iso.translation.vector;
                let c = &mut platform.camera;
                (c.x, c.y, c.z) = (t.x, t.y, t.z);
                (c.roll_deg, c.pitch_deg, c.yaw_deg) =
                    (roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees());
                tracing::info!(
                    frame,
                    "camera frame {frame:?} from its images, its mount {base} → {frame} from TF"
                );
            }
            Some(_) => tracing::info!(
                frame,
                "camera frame {frame:?} from its images ([camera] homography is calibrated: its mount is not needed)"
            ),
            None => tracing::warn!(
                frame,
                "camera frame {frame:?} from its images, but no transform {base} → {frame} in TF: the [camera] mount of the config is used"
            ),
        }
        platform.ros.camera_frame = frame;
    }
    Ok(())
}
