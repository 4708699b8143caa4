//! `convoi demo` writes CoNVOI's simulated run as `run.mcap`, in the form
//! `convoi run --record` writes: the sensors and outputs on their ROS topics,
//! the pose on `/tf`, the ground truth on `/sim/ground_truth/…`, the decisions
//! as JSON — and the Python `mcap` reader decodes every ROS message in it
//! with `mcap-ros2-support`.

mod common;

use std::process::Command;

#[test]
fn demo_writes_a_recording_other_readers_decode() {
    let out = std::env::temp_dir().join(format!("convoi-demo-record-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["demo", "--annotator", "--out"])
        .arg(&out)
        .output()
        .expect("run convoi demo");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let file = out.join("run.mcap");
    let bag = convoi_bag::Bag::read(&file).expect("run.mcap reads");
    assert!(!bag.truncated);
    let topics = bag.topics();
    for (topic, schema) in [
        ("/scan", "sensor_msgs/msg/LaserScan"),
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        (
            "/camera/image_raw/compressed",
            "sensor_msgs/msg/CompressedImage",
        ),
        ("/cmd_vel", "geometry_msgs/msg/Twist"),
        ("/convoi/reference_path", "nav_msgs/msg/Path"),
        (
            "/convoi/marked_image/compressed",
            "sensor_msgs/msg/CompressedImage",
        ),
        ("/sim/ground_truth/pose", "geometry_msgs/msg/PoseStamped"),
        ("/sim/ground_truth/context", "std_msgs/msg/String"),
    ] {
        let t = topics
            .get(topic)
            .unwrap_or_else(|| panic!("no {topic} in {topics:?}"));
        assert_eq!(t.schema, schema);
        assert!(t.count >= 1, "{topic}");
    }
    // As many decisions as decisions.jsonl has lines.
    let lines = std::fs::read_to_string(out.join("decisions.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(topics["/convoi/decisions"].count as usize, lines);
    // Each query carries its prompt and marker table, each answer who gave it.
    let decisions = common::bag::decisions(&bag);
    let queries: Vec<_> = decisions.iter().filter(|d| d["kind"] == "query").collect();
    assert!(!queries.is_empty(), "no query decision");
    for q in &queries {
        let prompt = q["prompt"].as_str().expect("query has its prompt");
        let markers = q["markers"].as_u64().unwrap();
        assert!(prompt.contains(&markers.to_string()), "{prompt}");
        assert_eq!(
            q["table"]["markers"].as_array().map(Vec::len),
            Some(markers as usize),
            "{q}"
        );
    }
    let answers: Vec<_> = decisions.iter().filter(|d| d["kind"] == "answer").collect();
    assert!(!answers.is_empty(), "no answer decision");
    for a in &answers {
        assert_eq!(a["provider"], "annotator (stand-in)", "{a}");
    }

    let report = common::bag::read_with_python(&file);
    assert_eq!(report["decode_failures"], 0, "{report}");
    assert_eq!(
        report["messages_read"].as_u64().unwrap() as usize,
        bag.messages.len()
    );
    let _ = std::fs::remove_dir_all(&out);
}
