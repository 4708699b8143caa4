//! convoi's MCAP files read back: every message type on its channel with its
//! schema and QoS, bit for bit; a file cut at any point after its first chunk
//! reads up to its last complete chunk.

use convoi_bag::{Bag, BagOptions, BagWriter};
use convoi_msgs::cdr;
use convoi_msgs::convert;
use convoi_msgs::msgs::{self, RosMessage};
use convoi_msgs::qos::Qos;
use std::time::Duration;

fn scan(i: u32) -> msgs::LaserScan {
    msgs::LaserScan {
        header: convert::header(
            convoi_core::time::Stamp(1_000_000_000 + i as i64 * 100_000_000),
            "laser",
        ),
        angle_min: -3.1,
        angle_max: 3.1,
        angle_increment: 0.1,
        range_min: 0.1,
        range_max: 30.0,
        ranges: (0..63).map(|k| 1.0 + (k + i) as f32 * 0.01).collect(),
        ..msgs::LaserScan::default()
    }
}

#[test]
fn messages_round_trip_with_schema_qos_and_times() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    w.ros_channel("/scan", &msgs::LaserScan::type_name(), Qos::SensorData)
        .unwrap();
    w.ros_channel("/goal_pose", &msgs::PoseStamped::type_name(), Qos::Latched)
        .unwrap();
    w.json_channel(
        "/convoi/decisions",
        "convoi.Decision",
        "{\"type\":\"object\"}",
    )
    .unwrap();
    for i in 0..20u32 {
        let t = 1_000_000_000 + u64::from(i) * 100_000_000;
        w.write("/scan", t + 5, t, &cdr::encode(&scan(i)).unwrap())
            .unwrap();
    }
    let goal = msgs::PoseStamped {
        header: convert::header(convoi_core::time::Stamp(1_050_000_000), "odom"),
        pose: convert::pose3(convoi_core::frames::Pose2::new(8.0, 0.0, 0.0)),
    };
    w.write(
        "/goal_pose",
        1_050_000_001,
        1_050_000_000,
        &cdr::encode(&goal).unwrap(),
    )
    .unwrap();
    w.write(
        "/convoi/decisions",
        1_060_000_000,
        1_060_000_000,
        br#"{"kind":"query","t":1.06}"#,
    )
    .unwrap();
    assert!(w.write("/nowhere", 0, 0, b"").is_err());
    w.finish().unwrap();

    let bag = Bag::read(&path).unwrap();
    assert!(!bag.truncated);
    assert_eq!(bag.profile, "ros2");
    assert!(bag.library.starts_with("convoi "), "{}", bag.library);
    let topics = bag.topics();
    assert_eq!(topics["/scan"].count, 20);
    assert_eq!(topics["/scan"].schema, "sensor_msgs/msg/LaserScan");
    assert_eq!(topics["/scan"].encoding, "cdr");
    assert_eq!(topics["/convoi/decisions"].encoding, "json");
    let scans: Vec<msgs::LaserScan> = bag
        .on("/scan")
        .map(|m| cdr::decode(&m.data, "LaserScan").unwrap())
        .collect();
    assert_eq!(scans, (0..20).map(scan).collect::<Vec<_>>());
    let first = bag.on("/scan").next().unwrap();
    assert_eq!(
        (first.log_time, first.publish_time),
        (1_000_000_005, 1_000_000_000)
    );
    let g: msgs::PoseStamped =
        cdr::decode(&bag.on("/goal_pose").next().unwrap().data, "PoseStamped").unwrap();
    assert_eq!(g, goal);
}

#[test]
fn a_cut_file_reads_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mcap");
    let mut w = BagWriter::create(
        &path,
        BagOptions {
            flush_interval: Duration::ZERO,
            ..BagOptions::default()
        },
    )
    .unwrap();
    w.ros_channel("/scan", &msgs::LaserScan::type_name(), Qos::SensorData)
        .unwrap();
    for i in 0..10u32 {
        let t = 1_000_000_000 + u64::from(i) * 100_000_000;
        // flush_interval 0: every message closes its chunk.
        w.write("/scan", t, t, &cdr::encode(&scan(i)).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
    let whole = std::fs::read(&path).unwrap();
    // Cut the file at 60 %: as a SIGKILL mid-write leaves it.
    let cut = dir.path().join("cut-60.mcap");
    std::fs::write(&cut, &whole[..whole.len() * 6 / 10]).unwrap();
    let bag = Bag::read(&cut).unwrap();
    assert!(bag.truncated);
    let n = bag.messages.len();
    assert!(
        (4..10).contains(&n),
        "{n} of 10 messages survive a cut at 60 %"
    );
    // What survives is exact.
    for (i, m) in bag.messages.iter().enumerate() {
        let s: msgs::LaserScan = cdr::decode(&m.data, "LaserScan").unwrap();
        assert_eq!(s, scan(i as u32));
    }
    // Garbage is an error naming the file, not a panic.
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    let err = Bag::read(&junk).unwrap_err().to_string();
    assert!(err.contains("junk.mcap"), "{err}");
}

#[test]
fn reading_holds_at_most_its_limit_and_scanning_holds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    w.json_channel("/convoi/decisions", "convoi.Decision", "{}")
        .unwrap();
    for i in 0..10u64 {
        w.write("/convoi/decisions", i, i, &[b' '; 1000]).unwrap();
    }
    w.finish().unwrap();
    // 10 000 message bytes: held within 10 000, refused by name within 9 999.
    assert_eq!(Bag::read_holding(&path, 10_000).unwrap().messages.len(), 10);
    let err = Bag::read_holding(&path, 9_999).unwrap_err().to_string();
    assert!(
        err.contains("its messages hold more than 9999 bytes, the most read into memory"),
        "{err}"
    );
    // The scan sees every message and keeps only their figures.
    let mut seen = 0;
    let summary = Bag::scan(&path, |m| seen += m.data.len()).unwrap();
    assert_eq!((seen, summary.messages), (10_000, 10));
    assert_eq!(summary.topics["/convoi/decisions"].bytes, 10_000);
}
