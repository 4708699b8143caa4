//! Conflicting inputs over DDS (issue #21 item 5): beside the robot
//! (`tests/dds/peer.py`, Cyclone DDS), a second Cyclone participant
//! (`tests/dds/intruder.py`) publishes odometry 5 m away from the robot's
//! and twists on convoi's cmd_vel. convoi must count both on its status
//! (`conflicts`), log each (rate-limited), stop while the interleaved
//! odometry jumps, and count them gone when the intruder leaves. Loopback
//! only (Cyclone through `tests/dds/cyclone-lo.xml`, convoi pinned to
//! 127.0.0.1); every wait bounded.

mod common;

use common::dds::{
    PeerEnv, domain, finish, robot_config, start_convoi, start_intruder, start_peer, test_dir,
};
use serde_json::Value;
use std::time::Duration;

#[test]
fn a_second_odometry_publisher_and_another_cmd_vel_writer_are_counted_and_logged() {
    let env = PeerEnv::get();
    let dir = test_dir("conflicts");
    let config = robot_config(&dir, "none", None);
    let d = domain(17);
    let convoi = start_convoi(&dir, &config, d, &[]);
    let peer = start_peer(&env, &dir, d, 26.0, &["--goal", "20,0"]);
    std::thread::sleep(Duration::from_secs(3));
    let mut intruder = start_intruder(
        &env,
        &dir,
        d,
        &["--duration", "8", "--odom", "5,0", "--cmd-vel", "0.1"],
    );
    let ended = intruder.wait_for(Duration::from_secs(40));
    let intruder_log = intruder.log_tail(10);
    let out = finish(peer, convoi, &dir, Duration::from_secs(60));
    let ctx = format!("{}{intruder_log}", out.context());
    assert!(
        ended.is_some_and(|s| s.success()),
        "intruder.py: {ended:?}\n{ctx}"
    );
    let report: Value = std::fs::read_to_string(dir.join("intruder.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| panic!("no intruder report\n{ctx}"));
    assert!(
        report["written"]["odom"].as_u64().unwrap_or(0) > 100,
        "{report}"
    );
    let statuses: Vec<Value> = report["statuses"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| serde_json::from_str(s["status"].as_str()?).ok())
                .collect()
        })
        .unwrap_or_default();
    assert!(statuses.len() >= 3, "too few statuses: {report}\n{ctx}");
    let conflicts = |s: &Value, key: &str| s["conflicts"][key].as_u64();
    // Both conflicts counted on the status while the intruder publishes.
    assert!(
        statuses
            .iter()
            .any(|s| conflicts(s, "odom_publishers") == Some(2)
                && conflicts(s, "cmd_vel_other_writers") == Some(1)),
        "no status counted 2 odometry publishers and 1 other cmd_vel writer: {:?}\n{ctx}",
        statuses.iter().map(|s| &s["conflicts"]).collect::<Vec<_>>()
    );
    // The interleaved odometry jumps about 4 m on every other message: the
    // robot stops and says why, and it never settles while both publish (every
    // status counting two publishers but the first, which may come before the
    // intruder's first message, says so).
    let stopped = |s: &Value| {
        s["state"] == "stopped: the odometry jumped farther than the robot can drive"
            && s["cmd_vel"]["v"] == 0.0
            && s["odometry_problem"]
                .as_str()
                .is_some_and(|p| p.starts_with("odometry jumped"))
    };
    let both: Vec<&Value> = statuses
        .iter()
        .filter(|s| conflicts(s, "odom_publishers") == Some(2))
        .collect();
    assert!(
        both.len() >= 3 && both[1..].iter().all(|s| stopped(s)),
        "not stopped while two odometry publishers interleave: {:?}\n{ctx}",
        both.iter()
            .map(|s| (&s["state"], &s["odometry_problem"]))
            .collect::<Vec<_>>()
    );
    // Logged, naming the topic, at most once per 10 s per topic (it lasted 8 s).
    let log = &out.convoi_log;
    let odom_lines = log
        .matches("conflicting publishers: 2 publishers on /odom")
        .count();
    let cmd_lines = log
        .matches("conflicting writers: 1 other writer(s) on /cmd_vel")
        .count();
    assert!(
        (1..=2).contains(&odom_lines) && (1..=2).contains(&cmd_lines),
        "expected one or two lines each, got {odom_lines} (odom) and {cmd_lines} (cmd_vel)\n{ctx}"
    );
    // When the intruder has gone (its participant deleted), counted gone.
    let last: Value = serde_json::from_str(out.report["last_status"].as_str().unwrap_or("{}"))
        .unwrap_or_else(|e| panic!("status is JSON: {e}\n{ctx}"));
    assert_eq!(
        conflicts(&last, "odom_publishers"),
        Some(1),
        "{last}\n{ctx}"
    );
    assert_eq!(
        conflicts(&last, "cmd_vel_other_writers"),
        Some(0),
        "{last}\n{ctx}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
