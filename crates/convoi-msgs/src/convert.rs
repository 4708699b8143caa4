//! Pure conversions between the ROS messages and the pipeline's types: no
//! I/O, no state, every failure a typed error that names the field. The DDS
//! node, the MCAP replay and the fuzzers all decode through these, so that a
//! message means the same wherever it came from.

use crate::msgs::{
    CompressedImage, Header, Image, LaserScan, Odometry, Path, Point, Pose, PoseStamped,
    Quaternion, StringMsg, TfMessage, Time, Transform, TransformStamped, Twist, TwistStamped,
    Vector3,
};
use convoi_core::camera::decode;
use convoi_core::frames::{
    MAX_POSITION, Pose2, position_in_bounds, quaternion_from_yaw, yaw_from_quaternion,
};
use convoi_core::odometry;
use convoi_core::planner::Command;
use convoi_core::quoted;
use convoi_core::scan;
use convoi_core::time::Stamp;
use image::RgbImage;
use thiserror::Error;

/// Largest decoded image, bytes (RGB): 64 MiB.
pub use convoi_core::camera::decode::MAX_DECODED_BYTES as MAX_IMAGE_BYTES;
/// Largest image side accepted, pixels (raw or compressed).
pub use convoi_core::camera::decode::MAX_IMAGE_SIDE;

/// Why a message cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConvertError {
    /// `header.stamp.nanosec` is not below 10⁹.
    #[error("header.stamp.nanosec = {0}: must be below 1000000000")]
    Nanosec(u32),
    /// The message is in another frame than expected (the frame it named cut
    /// to [`quoted::MAX_QUOTED_CHARS`] characters, as every outside string here).
    #[error("{field} = {got:?}, expected {expected:?}")]
    Frame {
        /// `header.frame_id` or `child_frame_id`.
        field: &'static str,
        /// The frame it named.
        got: String,
        /// The frame configured.
        expected: String,
    },
    /// The scan's header fields are unusable.
    #[error(transparent)]
    Scan(#[from] scan::ScanError),
    /// A pose or quaternion field is NaN, infinite or zero-length.
    #[error("{0} is not finite (or the quaternion has no length)")]
    NotFinite(&'static str),
    /// A position beyond [`MAX_POSITION`] on either axis.
    #[error(
        "{field}: position ({x:e}, {y:e}) m is out of bounds: |x| and |y| must be at most {MAX_POSITION:e} m"
    )]
    OutOfBounds {
        /// The pose field (or, for a goal given in the base frame, the goal in the odom frame).
        field: &'static str,
        /// Its x, metres.
        x: f64,
        /// Its y, metres.
        y: f64,
    },
    /// An image encoding convoi does not read.
    #[error("Image.encoding = {0:?} is not supported: use rgb8, bgr8, rgba8, bgra8 or mono8")]
    Encoding(String),
    /// A big-endian image (only 8-bit encodings are read; the flag must be 0 or 1).
    #[error("Image.is_bigendian = {0}: must be 0 or 1")]
    Endianness(u8),
    /// The image's size fields disagree with its data.
    #[error("Image {width}×{height}, step {step}: {message}")]
    Geometry {
        /// `width`.
        width: u32,
        /// `height`.
        height: u32,
        /// `step`.
        step: u32,
        /// What disagrees.
        message: String,
    },
    /// A compressed format convoi does not read.
    #[error("CompressedImage.format = {0:?} is not supported: jpeg or png")]
    Format(String),
    /// The compressed bytes do not decode.
    #[error("CompressedImage ({format}): {message}")]
    Decode {
        /// The format.
        format: &'static str,
        /// The decoder's message.
        message: String,
    },
}

/// The stamp of a header, as integer nanoseconds.
pub fn stamp(header: &Header) -> Result<Stamp, ConvertError> {
    header
        .stamp
        .to_nanos()
        .map(Stamp)
        .ok_or(ConvertError::Nanosec(header.stamp.nanosec))
}

/// `builtin_interfaces/Time` of a stamp (saturating at the range of `int32 sec`).
pub fn time(stamp: Stamp) -> Time {
    Time::from_nanos(stamp.0).unwrap_or(if stamp.0 < 0 {
        Time {
            sec: i32::MIN,
            nanosec: 0,
        }
    } else {
        Time {
            sec: i32::MAX,
            nanosec: 999_999_999,
        }
    })
}

/// A header with `stamp` and `frame`.
pub fn header(stamp: Stamp, frame: &str) -> Header {
    Header {
        stamp: time(stamp),
        frame_id: frame.to_string(),
    }
}

/// Checks that `got` is the `expected` frame.
pub fn expect_frame(field: &'static str, got: &str, expected: &str) -> Result<(), ConvertError> {
    if got == expected {
        Ok(())
    } else {
        Err(ConvertError::Frame {
            field,
            got: quoted::cut(got).into_owned(),
            expected: expected.to_string(),
        })
    }
}

/// A `sensor_msgs/LaserScan` in `lidar_frame` → its stamp and the scan.
pub fn scan_from_msg(
    msg: LaserScan,
    lidar_frame: &str,
) -> Result<(Stamp, scan::LaserScan), ConvertError> {
    expect_frame("header.frame_id", &msg.header.frame_id, lidar_frame)?;
    let stamp = stamp(&msg.header)?;
    let scan = scan::LaserScan {
        angle_min: msg.angle_min,
        angle_max: msg.angle_max,
        angle_increment: msg.angle_increment,
        time_increment: msg.time_increment,
        scan_time: msg.scan_time,
        range_min: msg.range_min,
        range_max: msg.range_max,
        ranges: msg.ranges,
        intensities: msg.intensities,
    };
    scan.validate()?;
    Ok((stamp, scan))
}

/// The scan as a `sensor_msgs/LaserScan` (the simulator's side).
pub fn scan_to_msg(stamp: Stamp, frame: &str, scan: &scan::LaserScan) -> LaserScan {
    LaserScan {
        header: header(stamp, frame),
        angle_min: scan.angle_min,
        angle_max: scan.angle_max,
        angle_increment: scan.angle_increment,
        time_increment: scan.time_increment,
        scan_time: scan.scan_time,
        range_min: scan.range_min,
        range_max: scan.range_max,
        ranges: scan.ranges.clone(),
        intensities: scan.intensities.clone(),
    }
}

/// The planar pose (x, y, yaw) of a 3-D pose; a position beyond
/// [`MAX_POSITION`] on either axis is refused ([`ConvertError::OutOfBounds`]).
pub fn pose2(pose: &Pose, what: &'static str) -> Result<Pose2, ConvertError> {
    let q = pose.orientation;
    let yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w).ok_or(ConvertError::NotFinite(what))?;
    let p = Pose2::new(pose.position.x, pose.position.y, yaw);
    if !p.is_finite() {
        return Err(ConvertError::NotFinite(what));
    }
    in_bounds(what, p.x, p.y)?;
    Ok(p)
}

/// (x, y) when it is within [`MAX_POSITION`], else the error naming `field`.
fn in_bounds(field: &'static str, x: f64, y: f64) -> Result<(f64, f64), ConvertError> {
    if position_in_bounds(x, y) {
        Ok((x, y))
    } else {
        Err(ConvertError::OutOfBounds { field, x, y })
    }
}

/// A planar pose as a 3-D pose at z = 0.
pub fn pose3(p: Pose2) -> Pose {
    let (x, y, z, w) = quaternion_from_yaw(p.yaw);
    Pose {
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: Quaternion { x, y, z, w },
    }
}

/// A `nav_msgs/Odometry` of `base_frame` in `odom_frame` → its stamp and the
/// planar odometry (forward speed and yaw rate from the body-frame twist).
pub fn odometry_from_msg(
    msg: &Odometry,
    odom_frame: &str,
    base_frame: &str,
) -> Result<(Stamp, odometry::Odometry), ConvertError> {
    expect_frame("header.frame_id", &msg.header.frame_id, odom_frame)?;
    expect_frame("child_frame_id", &msg.child_frame_id, base_frame)?;
    let stamp = stamp(&msg.header)?;
    let pose = pose2(&msg.pose.pose, "Odometry.pose.pose")?;
    let (v, w) = (msg.twist.twist.linear.x, msg.twist.twist.angular.z);
    if !(v.is_finite() && w.is_finite()) {
        return Err(ConvertError::NotFinite("Odometry.twist.twist"));
    }
    Ok((stamp, odometry::Odometry { pose, v, w }))
}

/// The planar odometry as a `nav_msgs/Odometry` (the simulator's side).
pub fn odometry_to_msg(
    stamp: Stamp,
    odom_frame: &str,
    base_frame: &str,
    odom: &odometry::Odometry,
) -> Odometry {
    let mut msg = Odometry {
        header: header(stamp, odom_frame),
        child_frame_id: base_frame.to_string(),
        ..Odometry::default()
    };
    msg.pose.pose = pose3(odom.pose);
    msg.twist.twist = twist(Command {
        v: odom.v,
        w: odom.w,
    });
    msg
}

/// The transform an odometry message states (its frame → its child frame,
/// REP 105's odom → base_link) as a `/tf` message, so a viewer can place
/// what is in the robot's frames.
pub fn tf_from_odometry(odom: &Odometry) -> TfMessage {
    let p = &odom.pose.pose;
    TfMessage {
        transforms: vec![TransformStamped {
            header: odom.header.clone(),
            child_frame_id: odom.child_frame_id.clone(),
            transform: Transform {
                translation: Vector3 {
                    x: p.position.x,
                    y: p.position.y,
                    z: p.position.z,
                },
                rotation: p.orientation,
            },
        }],
    }
}

/// A goal: a `geometry_msgs/PoseStamped` in `odom_frame`, or in `base_frame`
/// (relative to the robot at `robot`, the odom pose) → the goal point in the
/// odom frame. The goal as given and the goal in the odom frame are each
/// within [`MAX_POSITION`], or refused.
pub fn goal_from_msg(
    msg: &PoseStamped,
    odom_frame: &str,
    base_frame: &str,
    robot: Option<Pose2>,
) -> Result<(Stamp, (f64, f64)), ConvertError> {
    let (stamp, g) = goal_pose_from_msg(msg, odom_frame, base_frame, robot)?;
    Ok((stamp, (g.x, g.y)))
}

/// [`goal_from_msg`] with the goal's heading: the goal pose in the odom frame.
pub fn goal_pose_from_msg(
    msg: &PoseStamped,
    odom_frame: &str,
    base_frame: &str,
    robot: Option<Pose2>,
) -> Result<(Stamp, Pose2), ConvertError> {
    let stamp = stamp(&msg.header)?;
    let p = pose2(&msg.pose, "PoseStamped.pose")?;
    let frame = msg.header.frame_id.as_str();
    if frame == odom_frame {
        return Ok((stamp, p));
    }
    match robot {
        Some(robot) if frame == base_frame => {
            let g = robot.compose(p);
            in_bounds("PoseStamped.pose in the odom frame", g.x, g.y)?;
            Ok((stamp, g))
        }
        _ => Err(ConvertError::Frame {
            field: "header.frame_id",
            got: quoted::cut(frame).into_owned(),
            expected: odom_frame.to_string(),
        }),
    }
}

/// A command as a `geometry_msgs/Twist` (forward and yaw rate; the rest 0).
/// A non-finite command becomes zero: NaN is never put on the wire.
pub fn twist(c: Command) -> Twist {
    let (v, w) = if c.v.is_finite() && c.w.is_finite() {
        (c.v, c.w)
    } else {
        (0.0, 0.0)
    };
    Twist {
        linear: Vector3 {
            x: v,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: w,
        },
    }
}

/// A command as a `geometry_msgs/TwistStamped` in `frame`.
pub fn twist_stamped(stamp: Stamp, frame: &str, c: Command) -> TwistStamped {
    TwistStamped {
        header: header(stamp, frame),
        twist: twist(c),
    }
}

/// A received twist (the simulator reads cmd_vel with this): non-finite → zero.
pub fn command_from_twist(t: &Twist) -> Command {
    let (v, w) = (t.linear.x, t.angular.z);
    if v.is_finite() && w.is_finite() {
        Command { v, w }
    } else {
        Command::default()
    }
}

/// Odom-frame waypoints as a `nav_msgs/Path`, each pose heading to the next.
pub fn path_msg(stamp: Stamp, frame: &str, points: &[(f64, f64)]) -> Path {
    let poses = points
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| {
            let toward = points.get(i + 1).or(i.checked_sub(1).map(|j| &points[j]));
            let yaw = match toward {
                Some(&(nx, ny)) if i + 1 < points.len() => (ny - y).atan2(nx - x),
                Some(&(px, py)) => (y - py).atan2(x - px),
                None => 0.0,
            };
            PoseStamped {
                header: header(stamp, frame),
                pose: pose3(Pose2::new(x, y, yaw)),
            }
        })
        .collect();
    Path {
        header: header(stamp, frame),
        poses,
    }
}

/// A `sensor_msgs/Image` in rgb8, bgr8, rgba8, bgra8 or mono8 → RGB.
pub fn image_from_msg(msg: &Image) -> Result<RgbImage, ConvertError> {
    let channels = match msg.encoding.as_str() {
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" => 4,
        "mono8" | "8UC1" => 1,
        other => return Err(ConvertError::Encoding(quoted::cut(other).into_owned())),
    };
    if msg.is_bigendian > 1 {
        return Err(ConvertError::Endianness(msg.is_bigendian));
    }
    let (w, h, step) = (msg.width, msg.height, msg.step);
    let geometry = |message: String| ConvertError::Geometry {
        width: w,
        height: h,
        step,
        message,
    };
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(geometry(format!(
            "each side must be 1 to {MAX_IMAGE_SIDE} pixels"
        )));
    }
    let row = w as usize * channels;
    if (step as usize) < row {
        return Err(geometry(format!(
            "step is below width × {channels} = {row} bytes"
        )));
    }
    let need = step as usize * (h as usize - 1) + row;
    if msg.data.len() < need {
        return Err(geometry(format!(
            "data has {} bytes, needs {need}",
            msg.data.len()
        )));
    }
    let bgr = msg.encoding.starts_with("bgr");
    let mut out = RgbImage::new(w, h);
    for (y, dst) in out.rows_mut().enumerate() {
        let src = &msg.data[y * step as usize..][..row];
        for (px, s) in dst.zip(src.chunks_exact(channels)) {
            px.0 = match (channels, bgr) {
                (1, _) => [s[0]; 3],
                (_, true) => [s[2], s[1], s[0]],
                (_, false) => [s[0], s[1], s[2]],
            };
        }
    }
    Ok(out)
}

/// RGB as a `sensor_msgs/Image` (rgb8).
pub fn image_to_msg(stamp: Stamp, frame: &str, image: &RgbImage) -> Image {
    Image {
        header: header(stamp, frame),
        height: image.height(),
        width: image.width(),
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: image.width() * 3,
        data: image.as_raw().clone(),
    }
}

/// The format of a `sensor_msgs/CompressedImage`: `jpeg` or `png`, also as
/// image_transport writes it (`rgb8; jpeg compressed bgr8`).
pub fn compressed_format(format: &str) -> Result<image::ImageFormat, ConvertError> {
    let f = format.to_ascii_lowercase();
    if f.contains("jpeg") || f.contains("jpg") {
        Ok(image::ImageFormat::Jpeg)
    } else if f.contains("png") {
        Ok(image::ImageFormat::Png)
    } else {
        Err(ConvertError::Format(quoted::cut(format).into_owned()))
    }
}

/// A `sensor_msgs/CompressedImage` (JPEG or PNG) → RGB, with the decoder's
/// size and memory limits set ([`MAX_IMAGE_SIDE`], [`MAX_IMAGE_BYTES`]); a
/// JPEG without its end-of-image marker is refused as truncated.
pub fn image_from_compressed(msg: &CompressedImage) -> Result<RgbImage, ConvertError> {
    let format = compressed_format(&msg.format)?;
    let name = if format == image::ImageFormat::Png {
        "png"
    } else {
        "jpeg"
    };
    // Truncated JPEGs are refused there too (they would decode with a grey lower half).
    decode::decode_rgb(&msg.data, Some(format)).map_err(|e| ConvertError::Decode {
        format: name,
        message: e.to_string(),
    })
}

/// A JPEG as a `sensor_msgs/CompressedImage`.
pub fn compressed_jpeg(stamp: Stamp, frame: &str, jpeg: Vec<u8>) -> CompressedImage {
    CompressedImage {
        header: header(stamp, frame),
        format: "jpeg".into(),
        data: jpeg,
    }
}

/// Text as a `std_msgs/String`.
pub fn string_msg(text: impl Into<String>) -> StringMsg {
    StringMsg { data: text.into() }
}

/// A static transform `parent → child` as a planar pose of the child in the
/// parent (for the lidar); also returns the height and the roll and pitch
/// (for the camera).
pub fn transform_pose(t: &TransformStamped) -> Result<(Pose2, f64, f64, f64), ConvertError> {
    let tr = t.transform.translation;
    let q = t.transform.rotation;
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && n > 1e-9 && tr.x.is_finite() && tr.y.is_finite() && tr.z.is_finite()) {
        return Err(ConvertError::NotFinite("TransformStamped.transform"));
    }
    let (x, y, z, w) = (q.x / n, q.y / n, q.z / n, q.w / n);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    Ok((Pose2::new(tr.x, tr.y, yaw), tr.z, roll, pitch))
}

/// A transform as the isometry tf2 means (`parent_T_child`: maps points of
/// the child frame into the parent), its quaternion normalised; a
/// transform that is not finite or has no rotation is refused.
pub fn transform_isometry(t: &TransformStamped) -> Result<nalgebra::Isometry3<f64>, ConvertError> {
    let tr = t.transform.translation;
    let q = t.transform.rotation;
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && n > 1e-9 && tr.x.is_finite() && tr.y.is_finite() && tr.z.is_finite()) {
        return Err(ConvertError::NotFinite("TransformStamped.transform"));
    }
    let rotation =
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    Ok(nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(tr.x, tr.y, tr.z),
        rotation,
    ))
}

#[cfg(test)]
mod tests;
