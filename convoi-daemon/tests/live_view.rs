//! `convoi demo --live`: the run's channels over the Foxglove WebSocket
//! protocol, as Foxglove sees them — a client connects, is advertised the
//! scan, the camera and the decisions with their schemas, subscribes, and
//! decodes what it receives (CDR with convoi's ROS types, JSON). A viewer
//! that goes away mid-run does not stop the run. `convoi run` with `[live]
//! listen` serves its channels the same way, with nothing recorded to disk.

mod common;

// The client of convoi-live's protocol tests; not every helper is used here.
#[allow(dead_code)]
#[path = "../../crates/convoi-live/tests/foxglove_client/mod.rs"]
mod foxglove_client;

use convoi_ros::{cdr, msgs};
use foxglove_client::{Client, SDK_V1, channel_id};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn free_port() -> SocketAddr {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    l.local_addr().expect("local addr")
}

/// Connects once the demo's server is up (it starts after the models load).
fn connect(addr: SocketAddr, child: &mut std::process::Child) -> (Client, serde_json::Value) {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Ok(mut c) = Client::connect(addr, &[SDK_V1]) {
            assert_eq!(c.subprotocol.as_deref(), Some(SDK_V1));
            let info = c.expect_op("serverInfo", Duration::from_secs(10));
            return (c, info);
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!("convoi demo ended ({status}) before its live view accepted a connection");
        }
        assert!(
            Instant::now() < deadline,
            "no live view on {addr} within 60 s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The channels advertised until every topic of `wanted` is (bounded: 40 s).
fn advertised(client: &mut Client, wanted: &[&str]) -> Vec<serde_json::Value> {
    let mut channels: Vec<serde_json::Value> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(40);
    while !wanted
        .iter()
        .all(|t| channels.iter().any(|c| c["topic"] == *t))
    {
        assert!(
            Instant::now() < deadline,
            "not all of {wanted:?} advertised within 40 s: {channels:?}"
        );
        let advertise = client.expect_op("advertise", Duration::from_secs(40));
        channels.extend(
            advertise["channels"]
                .as_array()
                .cloned()
                .unwrap_or_default(),
        );
    }
    channels
}

#[test]
fn demo_live_serves_the_run_to_a_foxglove_client() {
    let out = std::env::temp_dir().join(format!("convoi-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let addr = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["demo", "--annotator", "--timeout", "20", "--live"])
        .arg(addr.to_string())
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start convoi demo");
    let (mut client, info) = connect(addr, &mut child);
    assert_eq!(info["name"], "convoi demo", "{info}");

    // Every channel is advertised (some once their first message is out).
    let wanted = [
        "/scan",
        "/odom",
        "/tf",
        "/camera/image_raw/compressed",
        "/convoi/decisions",
    ];
    let channels = advertised(&mut client, &wanted);
    let channel = |t: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == t)
            .cloned()
            .unwrap_or_default()
    };
    // The scan: CDR with the ros2msg schema rosbag2 writes.
    let scan = channel("/scan");
    assert_eq!(scan["encoding"], "cdr", "{scan}");
    assert_eq!(scan["schemaName"], "sensor_msgs/msg/LaserScan", "{scan}");
    assert_eq!(scan["schemaEncoding"], "ros2msg", "{scan}");
    assert!(
        scan["schema"]
            .as_str()
            .unwrap_or("")
            .contains("float32[] ranges"),
        "{scan}"
    );
    // The decisions: JSON with a JSON Schema.
    let decisions = channel("/convoi/decisions");
    assert_eq!(decisions["encoding"], "json", "{decisions}");
    assert_eq!(decisions["schemaEncoding"], "jsonschema", "{decisions}");
    assert_eq!(
        channel("/camera/image_raw/compressed")["schemaName"],
        "sensor_msgs/msg/CompressedImage"
    );

    client.subscribe(1, channel_id(&scan));
    client.subscribe(2, channel_id(&decisions));
    let (mut got_scan, mut got_decision) = (None, None);
    let deadline = Instant::now() + Duration::from_secs(40);
    while got_scan.is_none() || got_decision.is_none() {
        assert!(
            Instant::now() < deadline,
            "no scan and decision within 40 s"
        );
        let Some(m) = client.next_message_data(Duration::from_secs(40)) else {
            break;
        };
        match m.subscription_id {
            1 => got_scan = Some(m.payload),
            2 => got_decision = Some(m.payload),
            other => panic!("message for subscription {other}, which was never made"),
        }
    }
    let decoded: msgs::LaserScan =
        cdr::decode(&got_scan.expect("a scan"), "sensor_msgs/msg/LaserScan")
            .expect("the scan decodes");
    assert!(!decoded.ranges.is_empty());
    assert_eq!(decoded.header.frame_id, "laser");
    let decision: serde_json::Value =
        serde_json::from_slice(&got_decision.expect("a decision")).expect("decision JSON");
    assert!(decision["kind"].is_string(), "{decision}");

    // The viewer goes away; the run goes on to its end.
    drop(client);
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(Instant::now() < deadline, "convoi demo did not end");
        std::thread::sleep(Duration::from_millis(200));
    };
    let output = child.wait_with_output().expect("output");
    assert!(
        status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        String::from_utf8_lossy(&output.stdout).contains("live view: ws://"),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    assert!(out.join("run.mcap").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn run_serves_its_live_view_where_the_config_says() {
    let dir = std::env::temp_dir().join(format!("convoi-run-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let addr = free_port();
    let config = common::loopback_config(&dir);
    let text = std::fs::read_to_string(&config).unwrap();
    assert_eq!(
        text.matches("\nlisten = \"\"").count(),
        1,
        "the shipped [live] section changed"
    );
    std::fs::write(
        &config,
        text.replace("\nlisten = \"\"", &format!("\nlisten = \"{addr}\"")),
    )
    .unwrap();
    let domain = (150 + std::process::id() % 40).to_string();
    let _sim = common::Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args(["sim", "serve", "--duration", "60", "--config"])
            .arg(&config)
            .env("ROS_DOMAIN_ID", &domain)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start convoi sim serve"),
    );
    let mut run = common::Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args(["run", "--exit-after", "50", "--config"])
            .arg(&config)
            .env("ROS_DOMAIN_ID", &domain)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start convoi run"),
    );
    let (mut client, info) = connect(addr, &mut run.0);
    assert!(info["name"].is_string(), "{info}");
    let wanted = [
        "/scan",
        "/cmd_vel",
        "/convoi/decisions",
        "/convoi/status",
        "/tf_static",
    ];
    let channels = advertised(&mut client, &wanted);
    let cmd_vel = channels
        .iter()
        .find(|c| c["topic"] == "/cmd_vel")
        .unwrap()
        .clone();
    assert_eq!(
        cmd_vel["schemaName"], "geometry_msgs/msg/Twist",
        "{cmd_vel}"
    );
    // A subscribe refused as "Unknown channel ID" (as foxglove 0.30.3 did
    // for one sent within microseconds of the advertise) is sent again, at
    // most 5 times.
    client.subscribe(5, channel_id(&cmd_vel));
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut retries = 0;
    let m = loop {
        assert!(Instant::now() < deadline, "no twist within 20 s");
        match client.next_frame(Duration::from_secs(20)) {
            Some(foxglove_client::Frame::Binary(b)) => {
                break foxglove_client::decode_message_data(&b);
            }
            Some(foxglove_client::Frame::Json(v))
                if v["op"] == "status"
                    && v["message"]
                        .as_str()
                        .unwrap_or("")
                        .contains("Unknown channel")
                    && retries < 5 =>
            {
                retries += 1;
                std::thread::sleep(Duration::from_millis(50));
                client.subscribe(5, channel_id(&cmd_vel));
            }
            Some(foxglove_client::Frame::Json(_)) => {}
            Some(foxglove_client::Frame::Closed) | None => panic!("no twist within 20 s"),
        }
    };
    assert_eq!(m.subscription_id, 5);
    let twist: msgs::Twist = cdr::decode(&m.payload, "geometry_msgs/msg/Twist").expect("decodes");
    assert!(twist.linear.x.is_finite() && twist.angular.z.is_finite());
    // The status names this viewer in its `live` block, with what it holds
    // and lost.
    let status = channels
        .iter()
        .find(|c| c["topic"] == "/convoi/status")
        .unwrap()
        .clone();
    client.subscribe(6, channel_id(&status));
    let deadline = Instant::now() + Duration::from_secs(20);
    let live = loop {
        assert!(Instant::now() < deadline, "no status within 20 s");
        match client.next_frame(Duration::from_secs(20)) {
            Some(foxglove_client::Frame::Binary(b)) => {
                let m = foxglove_client::decode_message_data(&b);
                if m.subscription_id == 6 {
                    let text: msgs::StringMsg =
                        cdr::decode(&m.payload, "std_msgs/msg/String").expect("decodes");
                    let json: serde_json::Value =
                        serde_json::from_str(&text.data).expect("status JSON");
                    break json["live"].clone();
                }
            }
            Some(foxglove_client::Frame::Json(_)) => {}
            Some(foxglove_client::Frame::Closed) | None => panic!("no status within 20 s"),
        }
    };
    let viewers = live["viewers"].as_array().expect("live.viewers");
    assert_eq!(viewers.len(), 1, "{live}");
    assert_eq!(viewers[0]["subprotocol"], SDK_V1, "{live}");
    assert!(viewers[0]["sent"].as_u64().is_some_and(|n| n > 0), "{live}");
    assert!(viewers[0]["dropped"].is_u64(), "{live}");
    assert_eq!(live["refused_connections"], 0, "{live}");
    // Nothing was recorded: the live view needs no recording.
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert!(files.is_empty(), "{files:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
