//! MCAP files as `convoi bag info` and `convoi replay` read them:
//! `convoi_bag::Bag::from_bytes` (the code path of `Bag::read`, without the
//! file), then everything the bag exposes: the topics and their figures,
//! each topic's messages, the metadata records, the decisions as JSON, and
//! each message of a known ROS type decoded from CDR.
//!
//! Input: the file.
#![no_main]

use convoi_bag::Bag;
use convoi_msgs::cdr;
use convoi_msgs::msgs;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(bag) = Bag::from_bytes(data, "fuzz.mcap") else {
        return;
    };
    assert!(
        bag.messages
            .windows(2)
            .all(|w| w[0].log_time <= w[1].log_time),
        "messages out of log-time order"
    );
    let topics = bag.topics();
    let total: u64 = topics.values().map(|t| t.count).sum();
    assert_eq!(total, bag.messages.len() as u64);
    for (name, info) in &topics {
        assert_eq!(bag.on(name).count() as u64, info.count);
        assert!(info.first <= info.last);
    }
    for (name, _) in &bag.metadata {
        assert!(bag.metadata_named(name).is_some());
    }
    for m in &bag.messages {
        let d = &m.data;
        match m.schema.as_str() {
            "sensor_msgs/msg/LaserScan" => drop(cdr::decode::<msgs::LaserScan>(d, "LaserScan")),
            "nav_msgs/msg/Odometry" => drop(cdr::decode::<msgs::Odometry>(d, "Odometry")),
            "sensor_msgs/msg/Image" => drop(cdr::decode::<msgs::Image>(d, "Image")),
            "sensor_msgs/msg/CompressedImage" => {
                drop(cdr::decode::<msgs::CompressedImage>(d, "CompressedImage"))
            }
            "geometry_msgs/msg/PoseStamped" => {
                drop(cdr::decode::<msgs::PoseStamped>(d, "PoseStamped"))
            }
            "geometry_msgs/msg/Twist" => drop(cdr::decode::<msgs::Twist>(d, "Twist")),
            "tf2_msgs/msg/TFMessage" => drop(cdr::decode::<msgs::TfMessage>(d, "TFMessage")),
            _ if m.encoding == "json" => {
                drop(serde_json::from_slice::<serde_json::Value>(d));
            }
            _ => {}
        }
    }
});
