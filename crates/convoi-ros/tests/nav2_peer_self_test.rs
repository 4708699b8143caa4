//! The rclpy Nav2 peer of the end-to-end tests (`tests/ros/nav2_peer.py`)
//! works before convoi serves it: its `--self-test` serves NavigateToPose and
//! FollowPath from an rclpy action server in the same process and checks the
//! client's events (goals accepted, feedback with every field, preemption
//! aborting the first goal, a cancel, results, SpeedLimit sent, cmd_vel
//! received, /tf and /tf_static received). Fast DDS runs inside a network
//! namespace made here with only `lo` (needs root), removed afterwards.
//!
//! Needs `CONVOI_ROS_PYTHON` and `CONVOI_ROS_PEER_DIR` (scripts/ros-test-env.sh,
//! sourced by scripts/test-all); fails without them unless
//! `CONVOI_SKIP_MISSING_TEST_ENV` is set.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A network namespace with only `lo` (up, multicast routed to it), deleted on drop.
struct Netns(String);

impl Netns {
    fn new(tag: &str) -> Self {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let name = format!("convoi-{tag}-{}-{n}", std::process::id());
        let ip = |args: &[&str]| {
            let out = Command::new("ip").args(args).output().expect("run ip");
            assert!(
                out.status.success(),
                "ip {args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        };
        let _ = Command::new("ip")
            .args(["netns", "del", &name])
            .stderr(Stdio::null())
            .status();
        ip(&["netns", "add", &name]);
        let ns = Netns(name);
        ip(&["-n", &ns.0, "link", "set", "lo", "up"]);
        ip(&["-n", &ns.0, "link", "set", "lo", "multicast", "on"]);
        ip(&["-n", &ns.0, "route", "add", "224.0.0.0/4", "dev", "lo"]);
        ns
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["netns", "del", &self.0]).status();
    }
}

fn env_path(var: &str) -> Option<PathBuf> {
    match std::env::var_os(var) {
        Some(v) if !v.is_empty() => Some(PathBuf::from(v)),
        _ if std::env::var_os("CONVOI_SKIP_MISSING_TEST_ENV").is_some() => {
            eprintln!("{var} is not set and CONVOI_SKIP_MISSING_TEST_ENV is: skipping");
            None
        }
        _ => panic!(
            "{var} is not set: run scripts/test-all, or `source scripts/ros-test-env.sh` in \
             the repository root before `cargo test`"
        ),
    }
}

/// `nav2_peer.py ARGS` in `ns`, killed after 90 s.
fn run_peer(ns: &Netns, args: &[&str]) -> Option<Output> {
    let python = env_path("CONVOI_ROS_PYTHON")?;
    let dir = env_path("CONVOI_ROS_PEER_DIR")?;
    let mut child = Command::new("ip")
        .args(["netns", "exec", &ns.0])
        .arg(&python)
        .arg(dir.join("nav2_peer.py"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start nav2_peer.py");
    let deadline = Instant::now() + Duration::from_secs(90);
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Some(child.wait_with_output().expect("output"))
}

fn check(args: &[&str], must_contain: &[&str]) {
    let ns = Netns::new("peer");
    let Some(out) = run_peer(&ns, args) else {
        return;
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    let report = format!(
        "nav2_peer.py {args:?}: {}\nstdout:\n{stdout}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{report}");
    assert!(
        stdout.contains(r#""event": "self_test", "ok": true"#),
        "{report}"
    );
    for want in must_contain {
        assert!(stdout.contains(want), "no {want} in {report}");
    }
}

#[test]
fn follow_path_preempted_by_a_second_goal() {
    check(
        &["--self-test", "--duration", "60"],
        &[
            r#""status_name": "ABORTED""#,
            r#""status_name": "SUCCEEDED""#,
            r#""event": "cmd_vel""#,
        ],
    );
}

#[test]
fn navigate_to_pose_canceled() {
    check(
        &[
            "--self-test",
            "--duration",
            "60",
            "--navigate",
            "map",
            "1,2,0.5",
            "--cancel-after",
            "0.5",
            "--exit-after-results",
            "--tf-static",
            "map,odom,0,0,0",
            "--tf",
            "odom,base_link,0.5,0,0",
        ],
        &[
            r#""status_name": "CANCELED""#,
            r#""event": "cancel_response""#,
        ],
    );
}

#[test]
fn the_self_test_fails_when_a_check_fails() {
    let ns = Netns::new("peerbad");
    // cmd_vel recorded on a topic nobody publishes: "no cmd_vel ... received".
    let Some(out) = run_peer(
        &ns,
        &[
            "--self-test",
            "--duration",
            "60",
            "--record-cmd-vel",
            "nobody_publishes",
        ],
    ) else {
        return;
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains(r#""event": "self_test", "ok": false"#),
        "{stdout}"
    );
}
