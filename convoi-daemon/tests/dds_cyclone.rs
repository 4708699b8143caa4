//! `convoi run` against an independent ROS 2 implementation: the robot is
//! `tests/dds/peer.py` on Eclipse Cyclone DDS (the DDS of rmw_cyclonedds), a
//! lidar, odometry, a camera and a goal in a simulated corridor, driving from
//! the cmd_vel convoi publishes. Everything on loopback (Cyclone through
//! `tests/dds/cyclone-lo.xml`, convoi with `[ros] interfaces = ["127.0.0.1"]`),
//! each test on a DDS domain of its own.
//!
//! Needs `CONVOI_DDS_PYTHON` and `CONVOI_DDS_PEER_DIR` (scripts/test-all
//! sources scripts/dds-test-env.sh); without them every test fails.

mod common;

use common::dds::{
    Outcome, PeerEnv, domain, finish, report_twists, robot_config, start_convoi, start_peer,
    test_dir, use_clip_test_models, vlm_section,
};
use common::http::{openai_body, serve_for};
use serde_json::Value;
use std::time::Duration;

/// `[robot] radius` of the shipped TurtleBot 2 file.
const RADIUS: f64 = 0.18;
/// `[planner] stale_after` of the shipped file: a scan older than this stops the robot.
const STALE_AFTER: f64 = 0.5;
/// `[planner] rate_hz` = 10: one control period.
const PERIOD: f64 = 0.1;

fn f64_at(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key:?} in {v}"))
}

/// Plain DWA (no camera, so no VLM) against the peer with `peer_args`; the
/// peer ends at the goal or after `duration_s`.
fn dwa_run(
    name: &str,
    index: u16,
    duration_s: f64,
    peer_args: &[&str],
) -> (Outcome, std::path::PathBuf) {
    let env = PeerEnv::get();
    let dir = test_dir(name);
    let config = robot_config(&dir, "none", None);
    let d = domain(index);
    let convoi = start_convoi(&dir, &config, d, &[]);
    let peer = start_peer(&env, &dir, d, duration_s, peer_args);
    let out = finish(
        peer,
        convoi,
        &dir,
        Duration::from_secs_f64(duration_s + 30.0),
    );
    assert_eq!(
        out.convoi_status.and_then(|s| s.code()),
        Some(0),
        "convoi run did not exit 0 on SIGTERM\n{}",
        out.logs
    );
    assert!(
        out.convoi_log.contains("mode dwa"),
        "convoi did not run plain DWA\n{}",
        out.logs
    );
    (out, dir)
}

fn reaches_the_goal(name: &str, index: u16, scan_reliability: &str) {
    let (out, dir) = dwa_run(
        name,
        index,
        60.0,
        &[
            "--goal",
            "5,0",
            "--half-width",
            "1.5",
            "--scan-reliability",
            scan_reliability,
        ],
    );
    let r = &out.report;
    let ctx = out.context();
    eprintln!(
        "{scan_reliability}: reached {} in {:.1} s, min clearance {:.3}",
        r["reached_goal"], r["duration"], r["min_clearance"]
    );
    assert_eq!(
        r["reached_goal"], true,
        "the robot did not reach the goal\n{ctx}"
    );
    assert_eq!(r["exit_reason"], "goal", "{ctx}");
    assert!(
        out.peer_status.success(),
        "peer exit {}\n{ctx}",
        out.peer_status
    );
    assert!(
        f64_at(r, "min_clearance") > RADIUS,
        "the robot touched a wall (clearance {} ≤ radius {RADIUS})\n{ctx}",
        r["min_clearance"]
    );
    assert!(f64_at(r, "goal_distance") <= 0.3, "{ctx}");
    assert!(r["twist_count"].as_u64().unwrap_or(0) > 20, "{ctx}");
    // The status topic reached the peer too (plain DWA).
    let status: Value = serde_json::from_str(r["last_status"].as_str().unwrap_or("null"))
        .unwrap_or_else(|e| panic!("status is not JSON: {e}\n{ctx}"));
    assert_eq!(status["mode"], "dwa", "{ctx}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reaches_the_goal_with_best_effort_scans() {
    reaches_the_goal("goal-best-effort", 0, "best_effort");
}

#[test]
fn reaches_the_goal_with_reliable_scans() {
    reaches_the_goal("goal-reliable", 1, "reliable");
}

/// Plain DWA either steers around an obstacle on its way or, in the local
/// minimum an obstacle right on the line to the goal makes (the heading
/// term pulls straight at it), slows down and stands before it: never into it.
#[test]
fn an_obstacle_ahead_is_passed_or_stopped_at_without_a_collision() {
    let (ox, oy, or) = (2.5, 0.0, 0.4);
    let obstacle = format!("{ox},{oy},{or}");
    let (out, dir) = dwa_run(
        "obstacle",
        2,
        35.0,
        &[
            "--goal",
            "5,0",
            "--half-width",
            "1.5",
            "--obstacle",
            &obstacle,
        ],
    );
    let r = &out.report;
    let ctx = out.context();
    // World clearance: to the walls and the obstacle's surface, from the robot's centre.
    assert!(
        f64_at(r, "min_clearance") > RADIUS,
        "collision: clearance {} ≤ radius {RADIUS}\n{ctx}",
        r["min_clearance"]
    );
    let twists = report_twists(r);
    let end = twists.last().map_or(0.0, |t| t.0);
    let (x, y) = (f64_at(&r["final_pose"], "x"), f64_at(&r["final_pose"], "y"));
    eprintln!(
        "reached {}, final pose ({x:.2}, {y:.2}), min clearance {:.3}",
        r["reached_goal"], r["min_clearance"]
    );
    if r["reached_goal"] == true {
        // Around it: it turned off the straight line y = 0.
        assert!(
            twists.iter().any(|t| t.2.abs() > 0.1),
            "reached the goal through an obstacle without turning?\n{ctx}"
        );
    } else {
        // Not around it: standing before it, with no forward command for the last 5 s.
        assert!(
            x < ox - or,
            "neither at the goal nor stopped before the obstacle: final pose ({x:.2}, {y:.2})\n{ctx}"
        );
        let moving: Vec<_> = twists
            .iter()
            .filter(|t| t.0 > end - 5.0 && t.1.abs() > 0.02)
            .collect();
        assert!(
            twists.len() > 100 && moving.is_empty(),
            "stopped short of the goal but still driving: {moving:?}\n{ctx}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_robot_stops_within_a_period_of_the_scans_going_stale() {
    let (out, dir) = dwa_run(
        "stale-scan",
        3,
        10.0,
        &[
            "--goal",
            "8,0",
            "--half-width",
            "1.5",
            "--stop-scans-after",
            "4",
        ],
    );
    let r = &out.report;
    let ctx = out.context();
    let last_scan = r["nonzero_twists_after_scan_stop_s"]["last_scan_t_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no last scan time\n{ctx}"));
    let twists = report_twists(r);
    let zero = |&(_, v, w): &(f64, f64, f64)| v.abs() <= 1e-6 && w.abs() <= 1e-6;
    assert!(
        twists.iter().any(|t| t.0 < last_scan && !zero(t)),
        "the robot was not moving when the scans stopped\n{ctx}"
    );
    let first_zero = twists
        .iter()
        .find(|t| t.0 >= last_scan && zero(t))
        .unwrap_or_else(|| {
            panic!("no zero twist after the last scan (t = {last_scan:.3} s)\n{ctx}")
        })
        .0;
    // Stale once the newest scan's stamp is older than stale_after; the next
    // control step (≤ one period later) commands zero; 0.1 s for DDS and
    // scheduling on a loaded machine.
    let bound = STALE_AFTER + PERIOD + 0.1;
    eprintln!(
        "last scan at {last_scan:.3} s, first zero twist {:.3} s later",
        first_zero - last_scan
    );
    assert!(
        first_zero - last_scan <= bound,
        "the first zero twist came {:.3} s after the last scan (bound {bound:.1} s)\n{ctx}",
        first_zero - last_scan
    );
    let moving_after: Vec<_> = twists
        .iter()
        .filter(|t| t.0 > first_zero && !zero(t))
        .collect();
    assert!(
        moving_after.is_empty(),
        "non-zero twists after the first zero one ({first_zero:.3} s): {moving_after:?}\n{ctx}"
    );
    // And it kept commanding zero (the twists did not just stop).
    let zeros_after = twists.iter().filter(|t| t.0 > first_zero).count();
    assert!(
        zeros_after >= 20,
        "only {zeros_after} twists after the stop\n{ctx}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn another_domain_sees_nothing() {
    let env = PeerEnv::get();
    let dir = test_dir("other-domain");
    let config = robot_config(&dir, "none", None);
    let (ours, theirs) = (domain(4), domain(5));
    let convoi = start_convoi(&dir, &config, ours, &[]);
    let peer = start_peer(&env, &dir, theirs, 8.0, &["--goal", "5,0"]);
    let out = finish(peer, convoi, &dir, Duration::from_secs(40));
    let r = &out.report;
    let ctx = out.context();
    assert!(
        out.convoi_log.contains(&format!("joined domain {ours}")),
        "convoi is not on domain {ours}\n{ctx}"
    );
    assert!(
        r["scans_published"].as_u64().unwrap_or(0) > 50,
        "the peer did not run\n{ctx}"
    );
    assert_eq!(
        r["twist_count"], 0,
        "a twist crossed from domain {ours} to {theirs}\n{ctx}"
    );
    assert_eq!(r["status_received"], 0, "a status crossed domains\n{ctx}");
    assert_eq!(r["paths_received"], 0, "{ctx}");
    let _ = std::fs::remove_dir_all(&dir);
}

const KEY: &str = "sk-convoi-dds-test-0ddba11";
const KEY_VAR: &str = "CONVOI_TEST_DDS_VLM_KEY";

/// The camera topic (`raw` or `compressed`) into the VLM (a local HTTP
/// server playing an OpenAI-compatible provider that always answers
/// marker 1): convoi mode, with a path, a marked image, the context and the
/// status on DDS, and the image in the request.
fn camera_and_vlm(name: &str, index: u16, transport: &str) {
    let env = PeerEnv::get();
    let dir = test_dir(name);
    let (url, requests) = serve_for(200, openai_body("[1]"), 200, Duration::from_secs(90));
    let config = robot_config(&dir, transport, Some(&vlm_section(&url, KEY_VAR)));
    // CoNVOI needs the context: CLIP on the tiny generated models.
    use_clip_test_models(&config);
    let d = domain(index);
    let convoi = start_convoi(&dir, &config, d, &[(KEY_VAR, KEY)]);
    let peer = start_peer(
        &env,
        &dir,
        d,
        25.0,
        &["--goal", "8,0", "--half-width", "1.5", "--image", transport],
    );
    let out = finish(peer, convoi, &dir, Duration::from_secs(60));
    let r = &out.report;
    let ctx = out.context();
    let got: Vec<(String, String)> = requests.try_iter().collect();
    eprintln!(
        "{transport}: {} VLM requests; peer got {} paths, {} marked images, {} contexts, {} statuses; last status {}",
        got.len(),
        r["paths_received"],
        r["marked_images_received"],
        r["contexts_received"],
        r["status_received"],
        r["last_status"]
    );
    assert!(
        out.convoi_log.contains("mode convoi"),
        "convoi did not run in convoi mode\n{ctx}"
    );
    assert!(r["images_published"].as_u64().unwrap_or(0) >= 10, "{ctx}");

    // The VLM was asked, with the image.
    assert!(!got.is_empty(), "the VLM stand-in was never asked\n{ctx}");
    for (head, _) in &got {
        assert!(head.starts_with("POST /v1/chat/completions"), "{head}");
    }
    assert!(
        got.iter()
            .any(|(_, body)| body.contains("data:image/jpeg;base64,")),
        "no request carried an image\n{ctx}"
    );

    // What convoi published reached the peer.
    assert!(
        r["paths_received"].as_u64().unwrap_or(0) >= 1,
        "no reference path\n{ctx}"
    );
    let path = &r["last_path"];
    assert_eq!(path["frame_id"], "odom", "{ctx}");
    assert!(
        path["poses"].as_array().is_some_and(|p| !p.is_empty()),
        "an empty reference path\n{ctx}"
    );
    assert!(
        r["marked_images_received"].as_u64().unwrap_or(0) >= 1,
        "no marked image\n{ctx}"
    );
    let marked = &r["last_marked_image"];
    assert_eq!(marked["format"], "jpeg", "{ctx}");
    assert!(
        marked["bytes"].as_u64().unwrap_or(0) > 0,
        "an empty marked image\n{ctx}"
    );
    assert_eq!(marked["frame_id"], "camera", "{ctx}");
    assert!(
        marked["size"].as_array().is_some_and(|s| s.len() == 2),
        "the marked image does not decode as a JPEG\n{ctx}"
    );
    assert!(
        r["contexts_received"].as_u64().unwrap_or(0) >= 1,
        "no context\n{ctx}"
    );
    let context: Value = serde_json::from_str(r["last_context"].as_str().unwrap_or(""))
        .unwrap_or_else(|e| panic!("the context is not JSON: {e}\n{ctx}"));
    assert!(context["context"].is_string(), "{ctx}");
    // CLIP's probabilities over the catalogue's five contexts.
    let p = context["probabilities"]
        .as_object()
        .unwrap_or_else(|| panic!("no probabilities in the context\n{ctx}"));
    assert_eq!(p.len(), 5, "{context}");
    let sum: f64 = p.values().filter_map(Value::as_f64).sum();
    assert!(
        (sum - 1.0).abs() < 1e-3,
        "probabilities sum to {sum}: {context}"
    );
    assert!(
        p.contains_key(context["context"].as_str().unwrap_or("")),
        "{context}"
    );
    let status: Value = serde_json::from_str(r["last_status"].as_str().unwrap_or(""))
        .unwrap_or_else(|e| panic!("the status is not JSON: {e}\n{ctx}"));
    assert_eq!(status["mode"], "convoi", "{ctx}");
    assert!(
        status["received"]["images"].as_u64().unwrap_or(0) >= 1,
        "{ctx}"
    );

    assert_eq!(out.convoi_status.and_then(|s| s.code()), Some(0), "{ctx}");
    assert!(
        !out.convoi_log.contains(KEY),
        "the API key is in convoi's log"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn raw_camera_images_go_to_the_vlm_and_the_results_come_back() {
    camera_and_vlm("camera-raw", 6, "raw");
}

#[test]
fn compressed_camera_images_go_to_the_vlm_and_the_results_come_back() {
    camera_and_vlm("camera-compressed", 7, "compressed");
}

/// With `ros.extrinsics = "tf_static"` the lidar's pose comes from the
/// peer's `/tf_static` (base_link → laser), and the robot drives on it.
#[test]
fn the_lidar_pose_comes_from_tf_static() {
    let env = PeerEnv::get();
    let dir = test_dir("tf-static");
    let config = robot_config(&dir, "none", None);
    common::dds::set_config_key(&config, "ros", "extrinsics", "\"tf_static\"");
    let d = domain(8);
    let peer = start_peer(&env, &dir, d, 60.0, &["--goal", "5,0", "--tf"]);
    let convoi = start_convoi(&dir, &config, d, &[]);
    let out = finish(peer, convoi, &dir, Duration::from_secs(90));
    assert!(
        out.convoi_log.contains("extrinsics from /tf_static"),
        "the transform was not read\n{}",
        out.logs
    );
    assert_eq!(out.report["reached_goal"], true, "{}", out.logs);
}

/// Without the transform on `/tf_static` the daemon does not guess: it stops
/// after `tf_static_timeout_s`, naming the transform it waited for.
#[test]
fn a_missing_tf_static_transform_is_named_not_guessed() {
    let _env = PeerEnv::get();
    let dir = test_dir("tf-static-missing");
    let config = robot_config(&dir, "none", None);
    common::dds::set_config_key(&config, "ros", "extrinsics", "\"tf_static\"");
    common::dds::set_config_key(&config, "ros", "tf_static_timeout_s", "2.0");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["run", "--config"])
        .arg(&config)
        .env("ROS_DOMAIN_ID", domain(9).to_string())
        .env_remove("OPENAI_API_KEY")
        .output()
        .expect("run convoi run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("base_link → laser"), "{stderr}");
    assert!(stderr.contains("within 2 s"), "{stderr}");
}

/// Scans in a frame other than `ros.lidar_frame` are dropped, not guessed
/// at: the robot never moves, the log says why once, and the status counts
/// every dropped scan.
#[test]
fn scans_in_an_unexpected_frame_are_dropped_and_logged_once() {
    let env = PeerEnv::get();
    let dir = test_dir("wrong-frame");
    let config = robot_config(&dir, "none", None);
    let d = domain(10);
    let convoi = start_convoi(&dir, &config, d, &[]);
    let peer = start_peer(
        &env,
        &dir,
        d,
        8.0,
        &["--goal", "5,0", "--scan-frame", "base_scan"],
    );
    let out = finish(peer, convoi, &dir, Duration::from_secs(40));
    let r = &out.report;
    let ctx = out.context();
    assert!(r["scans_published"].as_u64().unwrap_or(0) > 50, "{ctx}");
    let moving = r["twists"]
        .as_array()
        .map(|t| {
            t.iter()
                .filter(|x| x[1].as_f64().unwrap_or(0.0) != 0.0)
                .count()
        })
        .unwrap_or(0);
    assert_eq!(
        moving, 0,
        "the robot moved on scans in the wrong frame\n{ctx}"
    );
    let why = "dropped: header.frame_id = \"base_scan\", expected \"laser\"";
    assert_eq!(
        out.convoi_log.matches(why).count(),
        1,
        "expected one log line {why:?}\n{ctx}"
    );
    let status: Value = serde_json::from_str(r["last_status"].as_str().unwrap_or("{}"))
        .unwrap_or_else(|e| panic!("status is JSON: {e}\n{ctx}"));
    assert!(
        status["received"]["dropped"].as_u64().unwrap_or(0) > 20,
        "dropped scans not counted: {status}"
    );
    assert_eq!(status["state"], "stopped: no recent scan", "{status}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A VLM and a camera without CLIP: CoNVOI cannot choose the behaviour
/// prompt, so the daemon runs plain DWA and says why, at start and on the
/// status topic.
#[test]
fn without_clip_it_runs_plain_dwa_and_says_why() {
    let env = PeerEnv::get();
    let dir = test_dir("no-clip");
    let config = robot_config(
        &dir,
        "raw",
        Some(&vlm_section("http://127.0.0.1:9", KEY_VAR)),
    );
    let d = domain(11);
    let convoi = start_convoi(&dir, &config, d, &[(KEY_VAR, KEY)]);
    let peer = start_peer(&env, &dir, d, 6.0, &["--goal", "5,0", "--image", "raw"]);
    let out = finish(peer, convoi, &dir, Duration::from_secs(40));
    let ctx = out.context();
    assert!(out.convoi_log.contains("mode dwa"), "{ctx}");
    let status: Value = serde_json::from_str(out.report["last_status"].as_str().unwrap_or("{}"))
        .unwrap_or_else(|e| panic!("status is JSON: {e}\n{ctx}"));
    assert_eq!(status["mode"], "dwa", "{status}");
    // Plain DWA decodes no camera frame (it subscribes the camera only to record it).
    assert!(
        out.report["images_published"].as_u64().unwrap_or(0) >= 5,
        "{ctx}"
    );
    assert_eq!(status["received"]["images"], 0, "{status}");
    assert!(
        status["notes"].as_array().is_some_and(|n| n
            .iter()
            .any(|x| x.as_str().is_some_and(|t| t.contains("no [clip] model")))),
        "{status}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
