//! Bags written by other people's libraries — the Python `rosbags` rosbag2
//! writer (storage MCAP, a directory bag as `ros2 bag record -s mcap` makes)
//! and `mcap-ros2-support`'s writer — read here, every message decoded with
//! convoi's own ROS types to the values the writer put in.

use convoi_bag::Bag;
use convoi_msgs::{cdr, convert, msgs};
use std::path::PathBuf;
use std::process::Command;

fn make_bags(dir: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let py = std::env::var("CONVOI_BAG_PYTHON")
        .expect("CONVOI_BAG_PYTHON is not set: run scripts/test-all");
    let peers = PathBuf::from(
        std::env::var("CONVOI_BAG_PEER_DIR")
            .expect("CONVOI_BAG_PEER_DIR is not set: run scripts/test-all"),
    );
    let out = Command::new(py)
        .arg(peers.join("make_bags.py"))
        .arg(dir)
        .args(extra)
        .output()
        .expect("run make_bags.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("make_bags.py prints JSON")
}

fn check(bag: &Bag, raw_images: bool) {
    let topics = bag.topics();
    assert_eq!(topics["/scan"].count, 100, "{topics:?}");
    assert_eq!(topics["/odom"].count, 500);
    assert_eq!(topics["/goal_pose"].count, 1);
    assert_eq!(topics["/camera/image_raw/compressed"].count, 20);
    assert_eq!(topics.contains_key("/camera/image_raw"), raw_images);
    for m in &bag.messages {
        match m.schema.as_str() {
            "sensor_msgs/msg/LaserScan" => {
                let s: msgs::LaserScan = cdr::decode(&m.data, "LaserScan").unwrap();
                let (stamp, scan) = convert::scan_from_msg(s, "laser").unwrap();
                assert_eq!(stamp.0 as u64, m.log_time);
                assert_eq!(scan.ranges.len(), 360);
                // Beam 90 looks straight at the wall 1.5 m to the right.
                assert!((scan.ranges[90] - 1.5).abs() < 1e-4, "{}", scan.ranges[90]);
                assert!(scan.ranges[0].is_infinite());
            }
            "nav_msgs/msg/Odometry" => {
                let o: msgs::Odometry = cdr::decode(&m.data, "Odometry").unwrap();
                let (stamp, odom) = convert::odometry_from_msg(&o, "odom", "base_link").unwrap();
                assert_eq!(stamp.0 as u64, m.log_time);
                assert!(odom.v == 0.3 && odom.pose.y == 0.0 && odom.pose.yaw == 0.0);
            }
            "geometry_msgs/msg/PoseStamped" => {
                let g: msgs::PoseStamped = cdr::decode(&m.data, "PoseStamped").unwrap();
                let (_, goal) = convert::goal_from_msg(&g, "odom", "base_link", None).unwrap();
                assert_eq!(goal, (8.0, 0.0));
            }
            "sensor_msgs/msg/CompressedImage" => {
                let c: msgs::CompressedImage = cdr::decode(&m.data, "CompressedImage").unwrap();
                assert_eq!(
                    convert::image_from_compressed(&c).unwrap().dimensions(),
                    (640, 360)
                );
            }
            "sensor_msgs/msg/Image" => {
                let i: msgs::Image = cdr::decode(&m.data, "Image").unwrap();
                assert_eq!(
                    convert::image_from_msg(&i).unwrap().dimensions(),
                    (640, 360)
                );
            }
            other => panic!("unexpected schema {other:?} on {}", m.topic),
        }
    }
}

#[test]
fn bags_from_rosbags_and_mcap_ros2_support_decode_with_convois_types() {
    let dir = tempfile::tempdir().unwrap();
    make_bags(dir.path(), &[]);
    // The rosbag2 directory (metadata.yaml + its .mcap), as `ros2 bag record -s mcap` leaves it.
    let rosbags = Bag::read(&dir.path().join("rosbags")).unwrap();
    assert!(!rosbags.truncated);
    assert_eq!(rosbags.profile, "ros2");
    check(&rosbags, true);
    let mcap_ros2 = Bag::read(&dir.path().join("mcap_ros2.mcap")).unwrap();
    check(&mcap_ros2, false);
    // Two independent serializers, the same bytes; and convoi's own encoding
    // of what it decoded gives them again.
    for topic in [
        "/scan",
        "/odom",
        "/goal_pose",
        "/camera/image_raw/compressed",
    ] {
        let a: Vec<_> = rosbags.on(topic).map(|m| m.data.clone()).collect();
        let b: Vec<_> = mcap_ros2.on(topic).map(|m| m.data.clone()).collect();
        assert_eq!(a, b, "{topic}");
    }
    for m in rosbags.on("/scan") {
        let s: msgs::LaserScan = cdr::decode(&m.data, "LaserScan").unwrap();
        let ours = cdr::encode(&s).unwrap();
        assert_eq!(ours, m.data[..ours.len()], "re-encoded scan differs");
    }
}

#[test]
fn a_bag_without_odometry_lacks_the_topic() {
    let dir = tempfile::tempdir().unwrap();
    make_bags(dir.path(), &["--no-odom", "--no-camera"]);
    let bag = Bag::read(&dir.path().join("rosbags")).unwrap();
    let topics = bag.topics();
    assert!(!topics.contains_key("/odom") && !topics.contains_key("/camera/image_raw/compressed"));
    assert_eq!(topics["/scan"].count, 100);
}
