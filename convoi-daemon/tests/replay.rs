//! `convoi replay`: a simulated run recorded by `convoi demo` (run.mcap)
//! replays through the control step with the recorded reference paths and
//! gives the recorded twists bit for bit; a bag from the Python `rosbags`
//! writer replays as plain DWA at the platform rate; a bag without odometry
//! is refused, naming the topic.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn convoi(args: &[&str], extra: &[&Path]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .args(extra)
        .output()
        .expect("run convoi")
}

fn turtlebot() -> PathBuf {
    common::repo().join("config/turtlebot2.toml")
}

#[test]
fn a_recorded_simulator_run_replays_bit_for_bit() {
    let out = std::env::temp_dir().join(format!("convoi-replay-demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let demo = convoi(&["demo", "--annotator", "--out"], &[&out]);
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    let r = convoi(
        &["replay", "--json", "--config"],
        &[&turtlebot(), &out.join("run.mcap")],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 100, "{s}");
    assert_eq!(s["compared"], steps, "{s}");
    assert_eq!(
        s["identical"], steps,
        "replayed twists differ from the recorded ones: {s}"
    );
    assert!(
        s["paths"].as_u64().unwrap() >= 1,
        "no reference path replayed: {s}"
    );
    assert_eq!(s["skipped"], 0, "{s}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn other_peoples_bags_replay_as_dwa_and_one_without_odometry_is_refused() {
    let dir = std::env::temp_dir().join(format!("convoi-replay-bags-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    common::bag::make_bags(&dir.join("full"), &[]);
    common::bag::make_bags(&dir.join("no-odom"), &["--no-odom"]);
    // A rosbag2 directory bag, no cmd_vel in it: steps at 10 Hz, driving to its goal.
    let r = convoi(
        &["replay", "--json", "--config"],
        &[&turtlebot(), &dir.join("full/rosbags")],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert!(
        (95..=100).contains(&s["steps"].as_u64().unwrap()),
        "10 s at 10 Hz: {s}"
    );
    assert_eq!(s["compared"], 0);
    assert_eq!(s["skipped"], 0, "{s}");
    let r = convoi(
        &["replay", "--config"],
        &[&turtlebot(), &dir.join("no-odom/rosbags")],
    );
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("has no messages on /odom (nav_msgs/msg/Odometry)"),
        "{err}"
    );
    // --topic renames an input; a bad one is named.
    let r = convoi(
        &["replay", "--topic", "lidar=/x", "--config"],
        &[&turtlebot(), &dir.join("full/rosbags")],
    );
    assert!(
        String::from_utf8_lossy(&r.stderr)
            .contains("the inputs are scan, odom, goal, path and cmd_vel")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
