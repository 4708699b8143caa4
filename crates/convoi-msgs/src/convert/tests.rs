use super::*;
use crate::msgs::{Odometry, PoseStamped};

fn hdr(frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: 12,
            nanosec: 345,
        },
        frame_id: frame.into(),
    }
}

#[test]
fn stamps_are_exact_nanoseconds_and_round_trip() {
    assert_eq!(stamp(&hdr("x")).unwrap(), Stamp(12_000_000_345));
    assert_eq!(time(Stamp(12_000_000_345)), hdr("x").stamp);
    assert_eq!(
        time(Stamp(-1)),
        Time {
            sec: -1,
            nanosec: 999_999_999
        }
    );
    let mut bad = hdr("x");
    bad.stamp.nanosec = 1_000_000_000;
    assert_eq!(stamp(&bad), Err(ConvertError::Nanosec(1_000_000_000)));
}

#[test]
fn scans_in_another_frame_or_with_bad_headers_are_refused() {
    let msg = LaserScan {
        header: hdr("laser"),
        angle_min: -1.0,
        angle_max: 1.0,
        angle_increment: 0.5,
        range_min: 0.1,
        range_max: 10.0,
        ranges: vec![1.0, f32::NAN, f32::INFINITY, 2.0, 3.0],
        ..LaserScan::default()
    };
    let (s, scan) = scan_from_msg(msg.clone(), "laser").unwrap();
    assert_eq!(s, Stamp(12_000_000_345));
    assert_eq!(scan.ranges.len(), 5);
    let err = scan_from_msg(msg.clone(), "base_scan").unwrap_err();
    assert!(
        err.to_string()
            .contains("\"laser\", expected \"base_scan\""),
        "{err}"
    );
    let mut zero = msg;
    zero.angle_increment = 0.0;
    assert!(matches!(
        scan_from_msg(zero, "laser"),
        Err(ConvertError::Scan(_))
    ));
}

/// Issue #21 item 11: a 200 KB frame_id, encoding or format is quoted cut to
/// 200 characters with its full length, not whole.
#[test]
fn outside_strings_in_errors_are_cut_with_their_length() {
    let huge = "x".repeat(200_000);
    let cut = format!("{}… (200000 bytes in all)", "x".repeat(200));
    let msg = LaserScan {
        header: hdr(&huge),
        angle_min: -1.0,
        angle_max: 1.0,
        angle_increment: 0.5,
        range_min: 0.1,
        range_max: 10.0,
        ranges: vec![1.0; 5],
        ..LaserScan::default()
    };
    let texts = [
        scan_from_msg(msg, "laser").unwrap_err().to_string(),
        image_from_msg(&Image {
            encoding: huge.clone(),
            ..Image::default()
        })
        .unwrap_err()
        .to_string(),
        compressed_format(&huge).unwrap_err().to_string(),
        goal_from_msg(
            &PoseStamped {
                header: hdr(&huge),
                pose: pose3(Pose2::new(1.0, 0.0, 0.0)),
            },
            "odom",
            "base_link",
            None,
        )
        .unwrap_err()
        .to_string(),
    ];
    for text in texts {
        assert!(text.len() < 400, "{} bytes: {}", text.len(), &text[..300]);
        assert!(text.contains(&cut), "{}", &text[..300]);
    }
}

#[test]
fn odometry_yaw_and_frames() {
    let o = convoi_core::odometry::Odometry {
        pose: Pose2::new(1.0, -2.0, 0.7),
        v: 0.3,
        w: -0.2,
    };
    let msg = odometry_to_msg(Stamp(5), "odom", "base_link", &o);
    let (s, back) = odometry_from_msg(&msg, "odom", "base_link").unwrap();
    assert_eq!(s, Stamp(5));
    assert!((back.pose.yaw - 0.7).abs() < 1e-12 && back.v == 0.3 && back.w == -0.2);
    assert!(odometry_from_msg(&msg, "odom", "base_footprint").is_err());
    let mut nan = msg.clone();
    nan.pose.pose.position.x = f64::NAN;
    assert_eq!(
        odometry_from_msg(&nan, "odom", "base_link"),
        Err(ConvertError::NotFinite("Odometry.pose.pose"))
    );
    let mut zero_q = Odometry::default();
    zero_q.header.frame_id = "odom".into();
    zero_q.child_frame_id = "base_link".into();
    zero_q.pose.pose.orientation = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 0.0,
    };
    assert!(odometry_from_msg(&zero_q, "odom", "base_link").is_err());
}

#[test]
fn goals_in_odom_or_base_frame_only() {
    let mut g = PoseStamped {
        header: hdr("odom"),
        pose: pose3(Pose2::new(4.0, 1.0, 0.0)),
    };
    assert_eq!(
        goal_from_msg(&g, "odom", "base_link", None).unwrap().1,
        (4.0, 1.0)
    );
    g.header.frame_id = "base_link".into();
    let (_, (x, y)) = goal_from_msg(
        &g,
        "odom",
        "base_link",
        Some(Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2)),
    )
    .unwrap();
    assert!(
        (x - 0.0).abs() < 1e-12 && (y - 4.0).abs() < 1e-12,
        "{x} {y}"
    );
    // Relative to the robot without a pose yet: refused, not guessed.
    assert!(goal_from_msg(&g, "odom", "base_link", None).is_err());
    g.header.frame_id = "map".into();
    assert!(goal_from_msg(&g, "odom", "base_link", Some(Pose2::default())).is_err());
}

#[test]
fn positions_beyond_the_bound_are_refused_naming_the_field() {
    let o = convoi_core::odometry::Odometry {
        pose: Pose2::new(1e300, 0.0, 0.0),
        v: 0.0,
        w: 0.0,
    };
    let msg = odometry_to_msg(Stamp(5), "odom", "base_link", &o);
    let err = odometry_from_msg(&msg, "odom", "base_link").unwrap_err();
    assert_eq!(
        err,
        ConvertError::OutOfBounds {
            field: "Odometry.pose.pose",
            x: 1e300,
            y: 0.0
        }
    );
    assert_eq!(
        err.to_string(),
        "Odometry.pose.pose: position (1e300, 0e0) m is out of bounds: \
         |x| and |y| must be at most 1e6 m"
    );
    // At the bound: accepted.
    let edge = convoi_core::odometry::Odometry {
        pose: Pose2::new(-MAX_POSITION, MAX_POSITION, 0.0),
        ..o
    };
    let msg = odometry_to_msg(Stamp(5), "odom", "base_link", &edge);
    assert!(odometry_from_msg(&msg, "odom", "base_link").is_ok());

    let mut g = PoseStamped {
        header: hdr("odom"),
        pose: pose3(Pose2::new(1.0, 1e308, 0.0)),
    };
    let err = goal_from_msg(&g, "odom", "base_link", None).unwrap_err();
    assert!(
        matches!(err, ConvertError::OutOfBounds { field: "PoseStamped.pose", y, .. } if y == 1e308),
        "{err}"
    );
    assert!(err.to_string().contains("1e308"), "{err}");
    // Relative to the robot, each part within the bound, the sum beyond it.
    g.header.frame_id = "base_link".into();
    g.pose = pose3(Pose2::new(0.6e6, 0.0, 0.0));
    let robot = Some(Pose2::new(0.6e6, 0.0, 0.0));
    let err = goal_from_msg(&g, "odom", "base_link", robot).unwrap_err();
    assert!(
        matches!(
            err,
            ConvertError::OutOfBounds {
                field: "PoseStamped.pose in the odom frame",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn twists_are_never_nan() {
    let t = twist(Command { v: 0.2, w: -0.1 });
    assert_eq!((t.linear.x, t.angular.z), (0.2, -0.1));
    let t = twist(Command {
        v: f64::NAN,
        w: 0.1,
    });
    assert_eq!(t, Twist::default());
    assert_eq!(command_from_twist(&t), Command::default());
}

#[test]
fn raw_images_in_every_encoding() {
    let mk = |encoding: &str, channels: usize, data: Vec<u8>| Image {
        header: hdr("camera"),
        height: 1,
        width: 2,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: (2 * channels + 1) as u32,
        data,
    };
    let rgb = image_from_msg(&mk("rgb8", 3, vec![1, 2, 3, 4, 5, 6, 0])).unwrap();
    assert_eq!(rgb.as_raw(), &vec![1, 2, 3, 4, 5, 6]);
    let bgr = image_from_msg(&mk("bgr8", 3, vec![1, 2, 3, 4, 5, 6, 0])).unwrap();
    assert_eq!(bgr.as_raw(), &vec![3, 2, 1, 6, 5, 4]);
    let mono = image_from_msg(&mk("mono8", 1, vec![7, 9, 0])).unwrap();
    assert_eq!(mono.as_raw(), &vec![7, 7, 7, 9, 9, 9]);
    let err = image_from_msg(&mk("yuv422", 2, vec![0; 5])).unwrap_err();
    assert!(err.to_string().contains("\"yuv422\""), "{err}");
    let short = image_from_msg(&mk("rgb8", 3, vec![1, 2, 3])).unwrap_err();
    assert!(short.to_string().contains("needs 6"), "{short}");
    let back = image_to_msg(Stamp(1), "camera", &rgb);
    assert_eq!(image_from_msg(&back).unwrap(), rgb);
}

#[test]
fn compressed_images_decode_and_garbage_is_an_error() {
    let img = RgbImage::from_fn(16, 8, |x, y| image::Rgb([x as u8 * 10, y as u8 * 20, 128]));
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let msg = CompressedImage {
        header: hdr("camera"),
        format: "rgb8; png compressed rgb8".into(),
        data: png,
    };
    assert_eq!(image_from_compressed(&msg).unwrap(), img);
    let jpeg = compressed_jpeg(
        Stamp(0),
        "camera",
        convoi_core::marking::encode_jpeg(&img, 90).unwrap(),
    );
    assert_eq!(image_from_compressed(&jpeg).unwrap().dimensions(), (16, 8));
    let garbage = CompressedImage {
        format: "jpeg".into(),
        data: vec![0xff, 0xd8, 1, 2, 3],
        ..CompressedImage::default()
    };
    assert!(matches!(
        image_from_compressed(&garbage),
        Err(ConvertError::Decode { format: "jpeg", .. })
    ));
    // A camera message cut short (the image crate alone decodes it, grey below the cut).
    let mut cut = jpeg.clone();
    cut.data.truncate(jpeg.data.len() * 2 / 3);
    match image_from_compressed(&cut) {
        Err(ConvertError::Decode {
            format: "jpeg",
            message,
        }) => {
            assert!(message.contains("truncated"), "{message}")
        }
        other => panic!("a truncated JPEG was accepted: {other:?}"),
    }
    let tiff = CompressedImage {
        format: "tiff".into(),
        ..CompressedImage::default()
    };
    assert_eq!(
        image_from_compressed(&tiff),
        Err(ConvertError::Format("tiff".into()))
    );
}

#[test]
fn paths_head_along_their_points() {
    let p = path_msg(Stamp(3), "odom", &[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]);
    assert_eq!(p.poses.len(), 3);
    let yaws: Vec<f64> = p
        .poses
        .iter()
        .map(|ps| pose2(&ps.pose, "p").unwrap().yaw)
        .collect();
    assert!((yaws[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!(yaws[1].abs() < 1e-12 && yaws[2].abs() < 1e-12, "{yaws:?}");
    assert_eq!(p.header.frame_id, "odom");
}

#[test]
fn static_transforms_give_planar_pose_height_and_tilt() {
    let (qx, qy, qz, qw) = (0.0, (0.1f64).sin(), 0.0, (0.1f64).cos()); // pitch 0.2 rad
    let t = TransformStamped {
        header: hdr("base_link"),
        child_frame_id: "camera".into(),
        transform: crate::msgs::Transform {
            translation: Vector3 {
                x: 0.05,
                y: 0.0,
                z: 0.5,
            },
            rotation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        },
    };
    let (p, z, roll, pitch) = transform_pose(&t).unwrap();
    assert_eq!((p.x, z), (0.05, 0.5));
    assert!(roll.abs() < 1e-12 && (pitch - 0.2).abs() < 1e-12 && p.yaw.abs() < 1e-12);
}
