//! convoi-live used by an independent client: the npm `@foxglove/ws-protocol`
//! 0.8.0 `FoxgloveClient` under Node (tests/npm_client/), on 127.0.0.1.
//!
//! - client.cjs reads: offering the legacy `foxglove.websocket.v1` alone (as
//!   Lichtblick does), `foxglove.sdk.v1` alone (as the Foxglove app does) and
//!   both; it is advertised a CDR channel, subscribes and decodes one
//!   `Message Data` frame. A client that subscribes late gets the latest
//!   message of each latched channel (`/tf_static`, the goal) with nothing
//!   published after it came.
//! - publish_goal.cjs publishes a geometry_msgs/PoseStamped the way the 3D
//!   panel's "Publish pose" does (client advertise, CDR written by
//!   `@foxglove/rosmsg2-serialization` with the panel's ROS 2 definitions,
//!   sendMessage): taken where the server offers the topic, decoded by
//!   convoi-msgs as a DDS goal is; refused with a `status` error where it
//!   does not.
//!
//! `scripts/live-test-env.sh` installs the packages (pinned) and sets
//! `CONVOI_LIVE_NODE` and `CONVOI_LIVE_NPM_CLIENT`; without them the tests
//! fail saying so, unless `CONVOI_SKIP_MISSING_TEST_ENV=1` asks for a skip.

use std::io::{BufRead, BufReader, Read};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use convoi_live::{ClientTopic, LiveOptions, LiveServer};
use convoi_msgs::msgs::PoseStamped;
use serde_json::Value;
use std_string::{STRING_DEFINITION, STRING_TYPE, cdr_string};

mod std_string;

/// `$var`, or `None` (a skip, said on stderr) when it is missing and
/// `CONVOI_SKIP_MISSING_TEST_ENV=1`; missing otherwise: a failure naming
/// what to run.
fn required_env(var: &str) -> Option<String> {
    match std::env::var(var) {
        Ok(v) => Some(v),
        Err(_) if std::env::var_os("CONVOI_SKIP_MISSING_TEST_ENV").is_some_and(|v| v == "1") => {
            eprintln!("{var} is not set: skipped (CONVOI_SKIP_MISSING_TEST_ENV=1)");
            None
        }
        Err(_) => panic!(
            "{var} is not set: run ./scripts/test-all (it installs and sets what the tests need), \
             or source scripts/live-test-env.sh; CONVOI_SKIP_MISSING_TEST_ENV=1 skips instead"
        ),
    }
}

/// Node and the directory of the scripts, or `None` (a skip).
fn npm_env() -> Option<(String, PathBuf)> {
    let node = required_env("CONVOI_LIVE_NODE")?;
    let client = PathBuf::from(required_env("CONVOI_LIVE_NPM_CLIENT")?);
    let dir = client
        .parent()
        .expect("CONVOI_LIVE_NPM_CLIENT is a file in the npm client's directory")
        .to_path_buf();
    Some((node, dir))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).expect("hex"))
        .collect()
}

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

/// A Node script running, its stdout lines collected by a thread.
struct Script {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Script {
    fn start(node: &str, script: PathBuf, args: &[String]) -> Script {
        let mut child = Command::new(node)
            .arg(script)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start node");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().take(100) {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Script { child, lines }
    }

    /// `n` lines as JSON, calling `meanwhile` every 50 ms until they came
    /// (bounded: 40 s); then the script's exit, which must be a success.
    fn json_lines(mut self, n: usize, mut meanwhile: impl FnMut()) -> Vec<Value> {
        let deadline = Instant::now() + Duration::from_secs(40);
        let mut got = Vec::new();
        while got.len() < n && Instant::now() < deadline {
            meanwhile();
            match self.lines.recv_timeout(Duration::from_millis(50)) {
                Ok(line) => got.push(line),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        // Bounded: the script exits once it printed (or on its own 30 s timeout).
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("wait for node") {
                break status;
            }
            if Instant::now() > deadline + Duration::from_secs(5) {
                let _ = self.child.kill();
                break self.child.wait().expect("wait for node");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = e.read_to_string(&mut stderr);
        }
        assert!(
            status.success() && got.len() == n,
            "node: {status}, {} of {n} lines, stderr: {stderr}, stdout: {got:?}",
            got.len()
        );
        got.iter()
            .map(|l| {
                serde_json::from_str(l.trim())
                    .unwrap_or_else(|e| panic!("output {l:?} is not JSON: {e}"))
            })
            .collect()
    }
}

/// client.cjs offering `protocols` (none: the client's own) reads one
/// message of `/chatter`, published until it does.
fn read_chatter(protocols: &[&str]) -> Option<Value> {
    let (node, dir) = npm_env()?;
    let server = LiveServer::start(loopback(), "convoi npm").expect("start");
    let cdr = cdr_string("hello npm");
    server.publish_cdr("/chatter", STRING_TYPE, STRING_DEFINITION, 1, &cdr);
    let mut args: Vec<String> = protocols
        .iter()
        .flat_map(|p| ["--protocol".to_string(), p.to_string()])
        .collect();
    args.push(format!("ws://{}", server.local_addr()));
    args.push("/chatter".into());
    // Published until the client prints what it decoded (it subscribes when
    // it sees the advertise; the protocol does not acknowledge that).
    let log_time: u64 = 1_700_000_000_987_654_321;
    let got = Script::start(&node, dir.join("client.cjs"), &args).json_lines(1, || {
        server.publish_cdr("/chatter", STRING_TYPE, STRING_DEFINITION, log_time, &cdr);
    });
    let got = got.into_iter().next().expect("one line");
    assert_eq!(got["serverName"], "convoi npm", "{got}");
    let channel = &got["channel"];
    assert_eq!(channel["topic"], "/chatter", "{got}");
    assert_eq!(channel["encoding"], "cdr", "{got}");
    assert_eq!(channel["schemaName"], STRING_TYPE, "{got}");
    assert_eq!(channel["schemaEncoding"], "ros2msg", "{got}");
    assert_eq!(channel["schema"], STRING_DEFINITION, "{got}");
    assert_eq!(got["timestamp"], log_time.to_string(), "{got}");
    assert_eq!(got["payloadHex"], hex(&cdr), "{got}");
    Some(got)
}

#[test]
fn the_npm_foxglove_client_reads_a_cdr_message_over_the_legacy_subprotocol() {
    if let Some(got) = read_chatter(&[]) {
        assert_eq!(got["protocol"], "foxglove.websocket.v1", "{got}");
    }
}

#[test]
fn the_npm_foxglove_client_reads_a_cdr_message_over_the_sdk_subprotocol() {
    // Alone, as the Foxglove app offers it.
    if let Some(got) = read_chatter(&["foxglove.sdk.v1"]) {
        assert_eq!(got["protocol"], "foxglove.sdk.v1", "{got}");
    }
    // Both, as newer Lichtblick offers them: the SDK's is chosen.
    if let Some(got) = read_chatter(&["foxglove.websocket.v1", "foxglove.sdk.v1"]) {
        assert_eq!(got["protocol"], "foxglove.sdk.v1", "{got}");
    }
}

#[test]
fn a_late_npm_subscriber_gets_the_latest_message_of_each_latched_channel() {
    let Some((node, dir)) = npm_env() else {
        return;
    };
    let server = LiveServer::start(loopback(), "convoi latched").expect("start");
    // Sent once each, before anyone is there: the mounts, and two goals
    // (the second replaces the first).
    let tf_static = cdr_string("mounts");
    let (first_goal, goal) = (cdr_string("goal 1"), cdr_string("goal 2"));
    server.publish_cdr_latched("/tf_static", STRING_TYPE, STRING_DEFINITION, 10, &tf_static);
    server.publish_cdr_latched(
        "/goal_pose",
        STRING_TYPE,
        STRING_DEFINITION,
        20,
        &first_goal,
    );
    server.publish_cdr_latched("/goal_pose", STRING_TYPE, STRING_DEFINITION, 30, &goal);
    // Not latched: a late subscriber gets nothing of it.
    server.publish_cdr(
        "/chatter",
        STRING_TYPE,
        STRING_DEFINITION,
        40,
        &cdr_string("gone"),
    );
    let args = [
        format!("ws://{}", server.local_addr()),
        "/tf_static".to_string(),
        "/goal_pose".to_string(),
    ];
    // Nothing is published while the client connects and subscribes.
    let got = Script::start(&node, dir.join("client.cjs"), &args).json_lines(2, || {});
    let of = |topic: &str| {
        got.iter()
            .find(|l| l["channel"]["topic"] == topic)
            .unwrap_or_else(|| panic!("no {topic} in {got:?}"))
    };
    assert_eq!(of("/tf_static")["payloadHex"], hex(&tf_static));
    assert_eq!(of("/tf_static")["timestamp"], "10");
    assert_eq!(
        of("/goal_pose")["payloadHex"],
        hex(&goal),
        "the latest goal"
    );
    assert_eq!(of("/goal_pose")["timestamp"], "30");
}

/// A server whose clients may publish on `/goal_pose`; what it gets, decoded
/// as the daemon decodes a DDS goal, comes out of the receiver, and each is
/// answered with an info status.
fn goal_server() -> (LiveServer, mpsc::Receiver<(String, PoseStamped)>) {
    let server = LiveServer::start_with(
        loopback(),
        LiveOptions {
            name: "convoi goals".into(),
            metadata: [("ROS_DISTRO".to_string(), "jazzy".to_string())].into(),
            client_topics: vec![ClientTopic {
                topic: "/goal_pose".into(),
                schema_names: vec![
                    "geometry_msgs/msg/PoseStamped".into(),
                    "geometry_msgs/PoseStamped".into(),
                ],
            }],
            client_publish_hint: String::new(),
        },
    )
    .expect("start");
    let (tx, rx) = mpsc::channel();
    server.on_client_message(move |m| {
        match convoi_msgs::cdr::decode::<PoseStamped>(&m.payload, "geometry_msgs/msg/PoseStamped") {
            Ok(pose) => {
                m.from
                    .info(&format!("goal taken in {}", pose.header.frame_id));
                let _ = tx.send((m.schema_name, pose));
            }
            Err(e) => m.from.error(&format!("goal does not decode: {e}")),
        }
    });
    (server, rx)
}

fn publish_goal(node: &str, dir: &std::path::Path, server: &LiveServer, extra: &[&str]) -> Value {
    let mut args: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    args.extend([
        format!("ws://{}", server.local_addr()),
        "/goal_pose".into(),
        "odom".into(),
        "2.5".into(),
        "-1.25".into(),
        "0.5".into(),
    ]);
    let got = Script::start(node, dir.join("publish_goal.cjs"), &args).json_lines(1, || {});
    got.into_iter().next().expect("one line")
}

fn statuses(got: &Value) -> Vec<(u64, String)> {
    got["statuses"]
        .as_array()
        .expect("statuses")
        .iter()
        .map(|s| {
            (
                s["level"].as_u64().expect("level"),
                s["message"].as_str().expect("message").to_owned(),
            )
        })
        .collect()
}

#[test]
fn a_pose_the_npm_client_publishes_where_the_server_offers_it_is_taken() {
    let Some((node, dir)) = npm_env() else {
        return;
    };
    let (server, goals) = goal_server();
    for protocol in ["foxglove.websocket.v1", "foxglove.sdk.v1"] {
        let got = publish_goal(
            &node,
            &dir,
            &server,
            &["--protocol", protocol, "--until", "goal taken"],
        );
        assert_eq!(got["protocol"], protocol, "{got}");
        assert_eq!(
            got["capabilities"],
            serde_json::json!(["clientPublish"]),
            "{got}"
        );
        assert_eq!(
            got["supportedEncodings"],
            serde_json::json!(["cdr"]),
            "{got}"
        );
        assert_eq!(got["metadata"]["ROS_DISTRO"], "jazzy", "{got}");
        assert_eq!(
            statuses(&got),
            [(0, "goal taken in odom".to_string())],
            "{got}"
        );
        let (schema, pose) = goals
            .recv_timeout(Duration::from_secs(5))
            .expect("the handler got the pose");
        assert_eq!(
            schema, "geometry_msgs/PoseStamped",
            "as the 3D panel names it"
        );
        assert_eq!(pose.header.frame_id, "odom");
        let p = &pose.pose;
        assert_eq!(
            (p.position.x, p.position.y, p.position.z),
            (2.5, -1.25, 0.0)
        );
        assert_eq!((p.orientation.x, p.orientation.y), (0.0, 0.0));
        assert!((2.0 * p.orientation.z.atan2(p.orientation.w) - 0.5).abs() < 1e-12);
        // The handler saw exactly the bytes the client wrote.
        assert_eq!(
            convoi_msgs::cdr::encode(&pose).expect("encodes"),
            unhex(got["payloadHex"].as_str().expect("hex")),
        );
    }
    // Another topic, or the goal topic with another schema: the advertise is
    // refused, and the message after it too.
    for (topic, schema, refusal) in [
        (
            "/cmd_vel",
            "geometry_msgs/msg/Twist",
            "clients may publish only on /goal_pose",
        ),
        (
            "/goal_pose",
            "geometry_msgs/msg/Pose",
            "schema \"geometry_msgs/msg/Pose\" is not accepted",
        ),
    ] {
        let mut args = vec![
            "--until".to_string(),
            "not advertised".to_string(),
            "--schema".to_string(),
            schema.to_string(),
            format!("ws://{}", server.local_addr()),
            topic.into(),
        ];
        args.extend(["odom", "1", "0", "0"].map(String::from));
        let got = Script::start(&node, dir.join("publish_goal.cjs"), &args).json_lines(1, || {});
        let got = &got[0];
        let s = statuses(got);
        assert_eq!(s.len(), 2, "{got}");
        assert_eq!(s[0].0, 2, "{got}");
        assert!(s[0].1.contains(refusal), "{got}");
        assert_eq!(s[1].0, 2, "{got}");
        assert!(s[1].1.contains("not advertised"), "{got}");
    }
    assert!(
        goals.try_recv().is_err(),
        "nothing else reached the handler"
    );
}

#[test]
fn without_client_topics_the_npm_clients_publish_is_refused() {
    let Some((node, dir)) = npm_env() else {
        return;
    };
    let server = LiveServer::start_with(
        loopback(),
        LiveOptions {
            client_publish_hint: "set [live] accept_goals = true".into(),
            ..LiveOptions::named("convoi no goals")
        },
    )
    .expect("start");
    let (tx, rx) = mpsc::channel();
    server.on_client_message(move |m| {
        let _ = tx.send(m.topic);
    });
    let got = publish_goal(&node, &dir, &server, &["--wait", "3"]);
    assert_eq!(got["capabilities"], serde_json::json!([]), "{got}");
    let s = statuses(&got);
    // The advertise and the message, each refused.
    assert_eq!(s.len(), 2, "{got}");
    for (level, message) in &s {
        assert_eq!(*level, 2, "{got}");
        assert_eq!(
            message,
            "client publishing is not enabled on this server: set [live] accept_goals = true"
        );
    }
    assert!(rx.try_recv().is_err(), "the handler got nothing");
}
