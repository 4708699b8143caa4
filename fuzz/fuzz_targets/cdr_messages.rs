//! CDR off the wire: `convoi_msgs::cdr::decode` for every type convoi
//! subscribes to (and the other types it reads from bags), then the pure
//! conversion the daemon applies, and a re-encode that must decode again to
//! the same bytes.
//!
//! Input: byte 0 picks the type, the rest is the CDR message with its
//! 4-byte encapsulation header.
#![no_main]

use convoi_core::frames::Pose2;
use convoi_msgs::cdr;
use convoi_msgs::convert;
use convoi_msgs::msgs::{self, RosMessage};
use libfuzzer_sys::fuzz_target;

/// Decodes as `T`; on success re-encodes, decodes and re-encodes, and checks
/// the two encodings agree (NaN payloads make `PartialEq` useless).
fn decode<T: RosMessage>(bytes: &[u8]) -> Option<T> {
    let msg: T = cdr::decode(bytes, T::NAME).ok()?;
    let again = cdr::encode(&msg).expect("a decoded message encodes");
    let back: T = cdr::decode(&again, T::NAME).expect("an encoded message decodes");
    assert_eq!(
        cdr::encode(&back).expect("encodes"),
        again,
        "{} does not round-trip",
        T::NAME
    );
    Some(msg)
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    match which % 11 {
        0 => {
            if let Some(m) = decode::<msgs::LaserScan>(bytes) {
                let frame = m.header.frame_id.clone();
                if let Ok((_, scan)) = convert::scan_from_msg(m, &frame) {
                    let _ = scan.readings().count();
                }
            }
        }
        1 => {
            if let Some(m) = decode::<msgs::Odometry>(bytes) {
                let _ = convert::odometry_from_msg(&m, &m.header.frame_id, &m.child_frame_id);
                let _ = convert::tf_from_odometry(&m);
            }
        }
        2 => {
            if let Some(m) = decode::<msgs::Image>(bytes)
                && let Ok(img) = convert::image_from_msg(&m)
            {
                assert_eq!((img.width(), img.height()), (m.width, m.height));
            }
        }
        3 => {
            if let Some(m) = decode::<msgs::CompressedImage>(bytes) {
                let _ = convert::image_from_compressed(&m);
            }
        }
        4 => {
            if let Some(m) = decode::<msgs::PoseStamped>(bytes) {
                let robot = Some(Pose2::new(1.0, -2.0, 0.5));
                let _ = convert::goal_from_msg(&m, "odom", &m.header.frame_id, robot);
                let _ = convert::goal_from_msg(&m, &m.header.frame_id, "base_link", None);
            }
        }
        5 => {
            if let Some(m) = decode::<msgs::TfMessage>(bytes) {
                for t in &m.transforms {
                    let _ = convert::stamp(&t.header);
                    let _ = convert::transform_pose(t);
                }
            }
        }
        6 => {
            let _ = decode::<msgs::CameraInfo>(bytes);
        }
        7 => {
            if let Some(m) = decode::<msgs::Twist>(bytes) {
                let c = convert::command_from_twist(&m);
                assert!(c.v.is_finite() && c.w.is_finite());
            }
        }
        8 => {
            if let Some(m) = decode::<msgs::TwistStamped>(bytes) {
                let _ = convert::stamp(&m.header);
                let _ = convert::command_from_twist(&m.twist);
            }
        }
        9 => {
            let _ = decode::<msgs::StringMsg>(bytes);
        }
        10 => {
            if let Some(m) = decode::<msgs::Path>(bytes) {
                for p in &m.poses {
                    let _ = convert::pose2(&p.pose, "Path.poses[].pose");
                }
            }
        }
        _ => unreachable!(),
    }
});
