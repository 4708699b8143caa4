//! `convoi replay`: a simulated run recorded by `convoi demo` (run.mcap)
//! replays through the control step with the recorded reference paths and
//! gives the recorded twists bit for bit; so does the whole pipeline with
//! the annotator on the recorded images (same queries, same answers), and
//! the recording the replay writes replays again; `--speed` paces it;
//! `--vlm live` asks a provider (an HTTP server on 127.0.0.1) on the recorded
//! images; a bag from the Python `rosbags` writer replays as plain DWA at
//! the platform rate; a bag without odometry is refused, naming the topic.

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

/// One `convoi demo` recording shared by the tests of this file.
fn demo_recording() -> &'static Path {
    static DEMO: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DEMO.get_or_init(|| {
        let out = std::env::temp_dir().join(format!("convoi-replay-demo-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let demo = convoi(&["demo", "--annotator", "--out"], &[&out]);
        assert!(
            demo.status.success(),
            "{}",
            String::from_utf8_lossy(&demo.stderr)
        );
        out.join("run.mcap")
    })
}

fn summary(r: &std::process::Output) -> serde_json::Value {
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    serde_json::from_slice(&r.stdout).expect("summary JSON")
}

fn assert_bit_for_bit(s: &serde_json::Value) {
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 100, "{s}");
    assert_eq!(s["compared"], steps, "{s}");
    assert_eq!(
        s["identical"], steps,
        "replayed twists differ from the recorded ones: {s}"
    );
    assert_eq!(s["skipped"], 0, "{s}");
}

#[test]
fn a_recorded_simulator_run_replays_bit_for_bit() {
    // The recorded answers (paths): the control step gives the same twists.
    let s = summary(&convoi(
        &["replay", "--json", "--config"],
        &[&turtlebot(), demo_recording()],
    ));
    assert_bit_for_bit(&s);
    assert_eq!(s["vlm"], "recorded");
    assert!(
        s["paths"].as_u64().unwrap() >= 1,
        "no reference path replayed: {s}"
    );
    assert!(
        s["queries"]["recorded_queries"].as_u64().unwrap() >= 1,
        "{s}"
    );
}

#[test]
fn the_whole_pipeline_replays_with_the_annotator_and_writes_a_recording_that_replays() {
    // The reference task runs on the recorded (JPEG) images, the annotator
    // answers on the world the recording names: same queries, same answers,
    // same twists as the simulated run.
    let dir = std::env::temp_dir().join(format!("convoi-replay-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("replayed.mcap");
    let s = summary(&convoi(
        &["replay", "--json", "--vlm", "annotator", "--out"],
        &[&out, Path::new("--config"), &turtlebot(), demo_recording()],
    ));
    assert_bit_for_bit(&s);
    assert_eq!(s["vlm"], "annotator");
    assert!(s["images"].as_u64().unwrap() > 10, "{s}");
    let q = &s["queries"];
    assert!(q["replayed_queries"].as_u64().unwrap() >= 1, "{s}");
    assert_eq!(q["replayed_queries"], q["recorded_queries"], "{s}");
    assert_eq!(q["replayed_answers"], q["recorded_answers"], "{s}");
    for k in [
        "other_time",
        "other_reason",
        "other_markers",
        "other_numbers",
    ] {
        assert_eq!(q[k], 0, "{k}: {s}");
    }
    // What the replay wrote: other readers decode it, and it replays itself.
    let report = common::bag::read_with_python(&out);
    assert_eq!(report["decode_failures"], 0, "{report}");
    let bag = convoi_bag::Bag::read(&out).unwrap();
    assert_eq!(
        bag.metadata_named("convoi.replay")
            .map(|m| m["vlm"].as_str()),
        Some("annotator")
    );
    assert!(bag.metadata_named("convoi.simulation").is_some());
    let topics = bag.topics();
    for t in [
        "/scan",
        "/odom",
        "/cmd_vel",
        "/convoi/reference_path",
        "/convoi/decisions",
        "/convoi/marked_image/compressed",
    ] {
        assert!(topics.contains_key(t), "{t} not in {topics:?}");
    }
    let again = summary(&convoi(
        &["replay", "--json", "--config"],
        &[&turtlebot(), &out],
    ));
    assert_bit_for_bit(&again);
    // --out never overwrites the recording it replays.
    let r = convoi(
        &["replay", "--out"],
        &[
            demo_recording(),
            Path::new("--config"),
            &turtlebot(),
            demo_recording(),
        ],
    );
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("would overwrite"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn speed_paces_the_replay_at_a_multiple_of_the_recorded_rate() {
    let bag = convoi_bag::Bag::read(demo_recording()).unwrap();
    let span = (bag.messages.last().unwrap().log_time - bag.messages[0].log_time) as f64 * 1e-9;
    let started = std::time::Instant::now();
    let s = summary(&convoi(
        &["replay", "--json", "--speed", "20", "--config"],
        &[&turtlebot(), demo_recording()],
    ));
    // Pacing sleeps until each message's time: it cannot be faster.
    assert!(
        started.elapsed().as_secs_f64() >= span / 20.0 * 0.95,
        "{span} s at 20× took {:?}",
        started.elapsed()
    );
    assert_bit_for_bit(&s);
    let r = convoi(
        &["replay", "--speed", "0", "--config"],
        &[&turtlebot(), demo_recording()],
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("--speed 0: allowed 0.01 to 1000"));
}

#[test]
fn live_replay_asks_the_configured_provider_on_the_recorded_images() {
    let dir = std::env::temp_dir().join(format!("convoi-replay-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // The replay of the demo recording takes about 100 s on an idle 2-core
    // machine and longer on a busy one: the server stays up to 10 minutes
    // (a server gone at 120 s refused the last queries of a slow run).
    let (url, requests) = common::http::serve_for(
        200,
        common::http::openai_body("[1, 2]"),
        200,
        std::time::Duration::from_secs(600),
    );
    let config = common::shipped_turtlebot(&dir, |text| {
        let head = &text[..text.find("\n[vlm]").expect("shipped file has [vlm]")];
        format!(
            "{head}\n[vlm]\ntimeout_s = 5.0\nmin_interval_s = 0.0\nmax_retries = 0\n\n[[vlm.provider]]\nname = \"local test\"\nbase_url = \"{url}/v1\"\nmodel = \"gpt-4o\"\napi_key_env = \"CONVOI_TEST_REPLAY_KEY\"\n"
        )
    });
    let out = dir.join("live.mcap");
    let r = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["replay", "--json", "--vlm", "live", "--out"])
        .arg(&out)
        .arg("--config")
        .arg(&config)
        .arg(demo_recording())
        .env("CONVOI_TEST_REPLAY_KEY", "sk-replay-test-key-77")
        .output()
        .expect("run convoi replay");
    let s = summary(&r);
    assert_eq!(s["vlm"], "live");
    let asked = requests.try_iter().count() as u64;
    assert!(asked >= 1, "no request reached the provider: {s}");
    assert_eq!(s["queries"]["replayed_queries"], asked, "{s}");
    // The answers became paths the control step followed: twists differ from the annotator's run.
    assert!(s["paths"].as_u64().unwrap() >= 1, "{s}");
    assert!(s["compared"].as_u64().unwrap() > 100, "{s}");
    let bag = convoi_bag::Bag::read(&out).unwrap();
    let answers: Vec<serde_json::Value> = common::bag::decisions(&bag)
        .into_iter()
        .filter(|d| d["kind"] == "answer")
        .collect();
    assert!(!answers.is_empty());
    assert_eq!(answers[0]["provider"], "local test");
    assert_eq!(answers[0]["raw"], "[1, 2]");
    assert_eq!(answers[0]["prompt_tokens"], 812);
    let bytes = std::fs::read(&out).unwrap();
    assert!(
        !bytes.windows(8).any(|w| w == b"sk-repla"),
        "the API key is in the replay's recording"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_annotator_needs_a_simulator_recording() {
    let dir = std::env::temp_dir().join(format!("convoi-replay-ann-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    common::bag::make_bags(&dir, &[]);
    let out = dir.join("replayed.mcap");
    // A robot's recording (as `convoi run` makes against `convoi sim serve`
    // too): said at once, --scenario or not, and no --out file is left.
    for scenario in [&[][..], &["--scenario", "corridor_right"][..]] {
        let r = convoi(
            &[
                &["replay", "--vlm", "annotator"][..],
                scenario,
                &["--config"],
            ]
            .concat(),
            &[&turtlebot(), &dir.join("rosbags"), Path::new("--out"), &out],
        );
        assert!(!r.status.success());
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("has no /sim/ground_truth/pose and no convoi.simulation metadata"),
            "{err}"
        );
        assert!(
            err.contains("replay it with --vlm recorded or --vlm live"),
            "{err}"
        );
        assert!(!out.exists(), "a refused replay left {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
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
    let out = dir.join("replayed.mcap");
    let r = convoi(
        &["replay", "--config"],
        &[
            &turtlebot(),
            &dir.join("no-odom/rosbags"),
            Path::new("--out"),
            &out,
        ],
    );
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("has no messages on /odom (nav_msgs/msg/Odometry)"),
        "{err}"
    );
    // The refusal leaves no --out file (it left the 354 bytes of a header).
    assert!(!out.exists(), "a refused replay left {}", out.display());
    // --topic renames an input; a bad one is named.
    let r = convoi(
        &["replay", "--topic", "lidar=/x", "--config"],
        &[&turtlebot(), &dir.join("full/rosbags")],
    );
    assert!(
        String::from_utf8_lossy(&r.stderr)
            .contains("the inputs are scan, odom, goal, image, compressed_image, path and cmd_vel")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
