//! `convoi run --record DIR` against the Cyclone DDS peer: every input as
//! received, every output and every decision goes into one MCAP file that
//! the Python `mcap` reader reads and whose every ROS message decodes with
//! `mcap-ros2-support`; `convoi bag info` agrees. A recording whose writer is
//! killed with SIGKILL is read up to its last complete chunk.

mod common;

use common::bag::{only_recording, read_with_python};
use common::dds::{
    PeerEnv, domain, finish, robot_config, set_config_key, start_convoi, start_peer, test_dir,
    use_clip_test_models, vlm_section,
};
use common::http::{openai_body, serve_for};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const KEY: &str = "sk-convoi-record-test-7e57";
const KEY_VAR: &str = "CONVOI_TEST_RECORD_VLM_KEY";

/// Turns recording on in `config`, into `dir/recordings`, and returns that directory.
fn record_into(config: &Path, dir: &Path) -> PathBuf {
    let recordings = dir.join("recordings");
    set_config_key(
        config,
        "record",
        "directory",
        &format!("{:?}", recordings.display().to_string()),
    );
    recordings
}

#[test]
fn a_recording_holds_inputs_outputs_and_decisions_and_decodes_elsewhere() {
    let env = PeerEnv::get();
    let dir = test_dir("record-full");
    let (url, _requests) = serve_for(200, openai_body("[1]"), 200, Duration::from_secs(90));
    let config = robot_config(&dir, "compressed", Some(&vlm_section(&url, KEY_VAR)));
    use_clip_test_models(&config);
    let recordings = record_into(&config, &dir);
    let d = domain(12);
    let convoi = start_convoi(&dir, &config, d, &[(KEY_VAR, KEY)]);
    let peer = start_peer(
        &env,
        &dir,
        d,
        15.0,
        &["--goal", "8,0", "--image", "compressed"],
    );
    let out = finish(peer, convoi, &dir, Duration::from_secs(60));
    assert!(out.convoi_log.contains("mode convoi"), "{}", out.logs);
    assert!(
        out.convoi_log.contains("recording finished"),
        "{}",
        out.logs
    );
    let file = only_recording(&recordings);

    let report = read_with_python(&file);
    assert_eq!(report["profile"], "ros2", "{report}");
    assert_eq!(report["truncated"], false, "{report}");
    assert_eq!(report["decode_failures"], 0, "{report}");
    let channels = report["channels"].as_array().unwrap();
    let by_topic = |t: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == t)
            .unwrap_or_else(|| panic!("no channel {t} in {report}"))
    };
    for (topic, schema) in [
        ("/scan", "sensor_msgs/msg/LaserScan"),
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/goal_pose", "geometry_msgs/msg/PoseStamped"),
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
        ("/convoi/context", "std_msgs/msg/String"),
        ("/convoi/status", "std_msgs/msg/String"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ] {
        let c = by_topic(topic);
        assert_eq!(c["schema_name"], schema, "{c}");
        assert_eq!(c["schema_encoding"], "ros2msg", "{c}");
        assert_eq!(c["message_encoding"], "cdr", "{c}");
        assert!(c["count"].as_u64().unwrap_or(0) >= 1, "{c}");
        let qos = c["metadata"]["offered_qos_profiles"].as_str().unwrap_or("");
        assert!(qos.starts_with("- history: keep_last"), "{c}");
    }
    assert!(
        by_topic("/scan")["count"].as_u64().unwrap() >= 100,
        "10 Hz for 15 s"
    );
    assert!(
        by_topic("/cmd_vel")["count"].as_u64().unwrap() >= 100,
        "10 Hz for 15 s"
    );
    let decisions = by_topic("/convoi/decisions");
    assert_eq!(decisions["message_encoding"], "json", "{decisions}");
    assert_eq!(decisions["schema_encoding"], "jsonschema", "{decisions}");
    assert!(decisions["count"].as_u64().unwrap() >= 3, "{decisions}");
    // The decision stream says what was asked, who answered and how.
    let bag = convoi_bag::Bag::read(&file).expect("convoi reads it");
    let stream = common::bag::decisions(&bag);
    let kind = |k: &'static str| stream.iter().filter(move |d| d["kind"] == k);
    assert!(
        kind("mode").any(|d| d["mode"] == "convoi"),
        "no mode record: {stream:?}"
    );
    let query = kind("query").next().expect("a query decision");
    assert!(
        !query["prompt"].as_str().unwrap_or("").is_empty(),
        "{query}"
    );
    assert!(
        query["table"]["markers"]
            .as_array()
            .is_some_and(|m| !m.is_empty()),
        "{query}"
    );
    let answer = kind("answer").next().expect("an answer decision");
    assert_eq!(answer["provider"], "local test", "{answer}");
    assert_eq!(answer["raw"], "[1]", "{answer}");
    assert_eq!(answer["numbers"], serde_json::json!([1]), "{answer}");
    // The key is never recorded.
    let bytes = std::fs::read(&file).unwrap();
    assert!(
        !bytes.windows(KEY.len()).any(|w| w == KEY.as_bytes()),
        "the API key is in the recording"
    );

    // convoi bag info reads the same file and counts the same.
    let info = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["bag", "info", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let info: Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["messages"], report["messages_read"], "{info}");
    assert!(
        info["decisions"]["query"].as_u64().unwrap_or(0) >= 1,
        "{info}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recording_killed_with_sigkill_is_read_up_to_its_last_chunk() {
    let env = PeerEnv::get();
    let dir = test_dir("record-kill");
    let config = robot_config(&dir, "none", None);
    let recordings = record_into(&config, &dir);
    let d = domain(13);
    let mut convoi = start_convoi(&dir, &config, d, &[]);
    let peer = start_peer(&env, &dir, d, 14.0, &["--goal", "20,0"]);
    // Let it record for 8 s, then kill it without a chance to finish the file.
    let started = Instant::now();
    std::thread::sleep(Duration::from_secs(8));
    convoi.child.kill().expect("SIGKILL convoi run");
    let _ = convoi.child.wait();
    let recorded_for = started.elapsed().as_secs_f64();
    drop(peer);
    let file = only_recording(&recordings);
    let report = read_with_python(&file);
    assert_eq!(report["truncated"], true, "{report}");
    assert_eq!(report["decode_failures"], 0, "{report}");
    let first = report["first_log_time"].as_u64().expect("messages survive");
    let last = report["last_log_time"].as_u64().unwrap();
    let kept = (last - first) as f64 * 1e-9;
    eprintln!(
        "SIGKILL after {recorded_for:.1} s: {} messages in {kept:.1} s of recording survive",
        report["messages_read"]
    );
    // Chunks are closed at least every second (record.flush_interval_s = 1).
    assert!(kept >= 4.0, "only {kept:.1} s survived the kill\n{report}");
    // Our own reader reads what survives too.
    let bag = convoi_bag::Bag::read(&file).unwrap();
    assert!(bag.truncated);
    assert_eq!(
        bag.messages.len() as u64,
        report["messages_read"].as_u64().unwrap()
    );
    // The status it published (and recorded) says what the recorder does.
    let status = bag
        .on("/convoi/status")
        .filter_map(|m| {
            let s: convoi_ros::msgs::StringMsg =
                convoi_ros::cdr::decode(&m.data, "std_msgs/msg/String").ok()?;
            serde_json::from_str::<Value>(&s.data).ok()
        })
        .last()
        .expect("a status message");
    let recording = &status["recording"];
    assert_eq!(recording["state"], "recording", "{status}");
    assert_eq!(recording["file"], file.display().to_string(), "{status}");
    assert!(recording["written"].as_u64().unwrap_or(0) > 0, "{status}");
    assert_eq!(recording["retries"], 0, "{status}");
    assert!(recording["error"].is_null(), "{status}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_plain_dwa_run_records_the_camera_so_it_replays_with_a_live_vlm() {
    // Plain DWA plans on no image; it used to neither subscribe nor record
    // the camera, so its recording could never be asked a VLM later.
    let env = PeerEnv::get();
    let dir = test_dir("record-dwa-camera");
    let config = robot_config(&dir, "compressed", None);
    let recordings = record_into(&config, &dir);
    let d = domain(14);
    let convoi = start_convoi(&dir, &config, d, &[]);
    let peer = start_peer(
        &env,
        &dir,
        d,
        12.0,
        &["--goal", "8,0", "--image", "compressed"],
    );
    let out = finish(peer, convoi, &dir, Duration::from_secs(60));
    assert!(out.convoi_log.contains("mode dwa"), "{}", out.logs);
    let file = only_recording(&recordings);
    let bag = convoi_bag::Bag::read(&file).expect("convoi reads it");
    let images = bag.on("/camera/image_raw/compressed").count();
    assert!(images >= 5, "{images} camera images recorded in plain DWA");

    // The same recording, replayed with a VLM (a stand-in on 127.0.0.1).
    let (url, requests) = serve_for(200, openai_body("[1]"), 100, Duration::from_secs(90));
    let replay_config = robot_config(
        &dir.join("replay"),
        "compressed",
        Some(&vlm_section(&url, KEY_VAR)),
    );
    let replay = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .arg("replay")
        .arg(&file)
        .arg("--config")
        .arg(&replay_config)
        .args(["--vlm", "live", "--json"])
        .env(KEY_VAR, KEY)
        .env_remove("OPENAI_API_KEY")
        .env_remove("CREDENTIALS_DIRECTORY")
        .output()
        .expect("run convoi replay");
    let stderr = String::from_utf8_lossy(&replay.stderr);
    assert!(replay.status.success(), "{stderr}");
    let summary: Value = serde_json::from_slice(&replay.stdout).expect("the summary as JSON");
    assert_eq!(summary["camera"], true, "{summary}");
    let asked = summary["queries"]["replayed_queries"].as_u64().unwrap_or(0);
    assert!(asked >= 1, "no query replayed: {summary}\n{stderr}");
    assert!(
        requests.try_iter().count() >= 1,
        "the VLM stand-in was never asked"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
