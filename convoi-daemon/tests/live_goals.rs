//! Issue #24's live view, end to end: `convoi run` drives `convoi sim serve
//! --no-goal`'s robot (DDS on loopback, plain DWA) and serves its live view
//! on 127.0.0.1, read and written by the npm `@foxglove/ws-protocol`
//! `FoxgloveClient` (crates/convoi-live/tests/npm_client/, under Node).
//!
//! - With `[live] accept_goals = true` the client publishes a
//!   geometry_msgs/PoseStamped on `/goal_pose` the way the 3D panel's
//!   "Publish pose" does (client advertise + sendMessage, CDR): it becomes
//!   the goal (the server says so in `status` messages, and that it was
//!   reached) and the simulated robot drives to it; a client that connects
//!   after that and subscribes gets `/tf_static` (sent once, at the start)
//!   and the goal (sent once) from the latched channels.
//! - Without it the same publish is refused with a `status` error and the
//!   robot does not move.
//!
//! The world is an empty 12 m square room, the robot at its centre facing
//! +x; sim serve's poses are odom. Needs `CONVOI_LIVE_NODE` and
//! `CONVOI_LIVE_NPM_CLIENT` (scripts/live-test-env.sh, sourced by
//! scripts/test-all); fails without them unless
//! `CONVOI_SKIP_MISSING_TEST_ENV=1`.

mod common;

use common::dds::set_key;
use common::process::{sigterm, wait_exit};
use common::{Reap, loopback_config, test_env_path};
use convoi_ros::{cdr, msgs};
use serde_json::Value;
use std::io::Read;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// An empty room, 12 m × 12 m; the goal sim serve judges is (2, 0).
fn room() -> String {
    common::rooms::empty_room(
        "e2e_live_room",
        "An empty 12 m square room for the live view's goal tests.",
        6.0,
        2.0,
    )
}

/// What convoi logs once it plans on scans (it can drive from then on).
const READY_LINE: &str = "first scan planned on: ready";

fn free_port() -> SocketAddr {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    l.local_addr().expect("local addr")
}

/// sim serve and convoi run with its live view on `live`.
struct Stack {
    sim: Reap,
    run: Reap,
    dir: PathBuf,
    live: SocketAddr,
    node: PathBuf,
    scripts: PathBuf,
}

impl Stack {
    /// sim serve (`--no-goal`, `sim_args`) and convoi run with `[live]`
    /// listening on a free loopback port and `accept_goals` as given, on ROS
    /// domain `domain`, once convoi plans on scans; `None` when the npm
    /// client is missing and may be skipped.
    fn start(tag: &str, domain: u32, accept_goals: bool, sim_args: &[&str]) -> Option<Stack> {
        let node = test_env_path("CONVOI_LIVE_NODE")?;
        let client = test_env_path("CONVOI_LIVE_NPM_CLIENT")?;
        let scripts = client
            .parent()
            .expect("the npm client's directory")
            .to_path_buf();
        let dir =
            std::env::temp_dir().join(format!("convoi-live-goals-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = dir.join("scenario.toml");
        std::fs::write(&scenario, room()).unwrap();
        let live = free_port();
        let sim_config = loopback_config(&dir.join("sim"));
        let run_config = loopback_config(&dir.join("run"));
        let text = std::fs::read_to_string(&run_config).unwrap();
        let text = set_key(&text, "live", "listen", &format!("\"{live}\""));
        let text = set_key(&text, "live", "accept_goals", &accept_goals.to_string());
        std::fs::write(&run_config, text).unwrap();
        let domain = domain.to_string();
        let file = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
        let sim = Reap(
            Command::new(env!("CARGO_BIN_EXE_convoi"))
                .args([
                    "sim",
                    "serve",
                    "--no-goal",
                    "--duration",
                    "120",
                    "--scenario",
                ])
                .arg(&scenario)
                .arg("--config")
                .arg(&sim_config)
                .arg("--report")
                .arg(dir.join("sim.json"))
                .args(sim_args)
                .env("ROS_DOMAIN_ID", &domain)
                .stdout(file("sim.out"))
                .stderr(file("sim.err"))
                .spawn()
                .expect("start convoi sim serve"),
        );
        let run = Reap(
            Command::new(env!("CARGO_BIN_EXE_convoi"))
                .args(["run", "--config"])
                .arg(&run_config)
                .env("ROS_DOMAIN_ID", &domain)
                .env_remove("NOTIFY_SOCKET")
                .stdout(Stdio::null())
                .stderr(file("run.log"))
                .spawn()
                .expect("start convoi run"),
        );
        let mut stack = Stack {
            sim,
            run,
            dir,
            live,
            node,
            scripts,
        };
        stack.wait_ready();
        Some(stack)
    }

    fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(name)).unwrap_or_default()
    }

    /// Until convoi logs [`READY_LINE`] (at most 60 s).
    fn wait_ready(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(60);
        while !self.read("run.log").contains(READY_LINE) {
            let gone = self.run.0.try_wait().ok().flatten().is_some()
                || self.sim.0.try_wait().ok().flatten().is_some();
            assert!(
                !gone && Instant::now() < deadline,
                "convoi did not get ready{}\nconvoi run:\n{}\nsim serve:\n{}{}",
                if gone {
                    " (a process ended)"
                } else {
                    " in 60 s"
                },
                self.read("run.log"),
                self.read("sim.out"),
                self.read("sim.err")
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// `script` of the npm client with `args` (the live view's URL first),
    /// killed after `limit`; its JSON lines. It must exit 0.
    fn npm(&self, script: &str, args: &[&str], limit: Duration) -> Vec<Value> {
        let mut child = Command::new(&self.node)
            .arg(self.scripts.join(script))
            .arg(format!("ws://{}", self.live))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start node");
        let status = wait_exit(&mut child, limit);
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        let (mut out, mut err) = (String::new(), String::new());
        if let Some(mut o) = child.stdout.take() {
            let _ = o.read_to_string(&mut out);
        }
        if let Some(mut e) = child.stderr.take() {
            let _ = e.read_to_string(&mut err);
        }
        assert!(
            status.is_some_and(|s| s.success()),
            "node {script} {args:?}: {status:?}\nstdout: {out}\nstderr: {err}\nconvoi run:\n{}",
            self.read("run.log")
        );
        out.lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
            .collect()
    }

    /// Stops sim serve (its report is written) and convoi (SIGTERM); the
    /// report and convoi's log.
    fn finish(&mut self) -> (Value, String) {
        if self.sim.0.try_wait().ok().flatten().is_none() {
            sigterm(&self.sim.0);
        }
        let sim = wait_exit(&mut self.sim.0, Duration::from_secs(15));
        sigterm(&self.run.0);
        let run = wait_exit(&mut self.run.0, Duration::from_secs(15));
        let log = self.read("run.log");
        assert!(
            sim.is_some() && run.is_some(),
            "sim serve ({sim:?}) or convoi ({run:?}) did not end:\n{log}"
        );
        let report = serde_json::from_str(&self.read("sim.json")).unwrap_or_else(|e| {
            panic!(
                "sim serve's report: {e}\n{}{}",
                self.read("sim.out"),
                self.read("sim.err")
            )
        });
        (report, log)
    }

    fn done(self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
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

fn payload(line: &Value) -> Vec<u8> {
    let hex = line["payloadHex"].as_str().expect("payloadHex");
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
        .collect()
}

fn final_pose(report: &Value) -> (f64, f64) {
    let p = &report["final_pose"];
    (p[0].as_f64().unwrap(), p[1].as_f64().unwrap())
}

#[test]
fn a_goal_published_from_the_viewer_drives_the_robot_there_and_is_latched() {
    let domain = 200 + std::process::id() % 15;
    let Some(mut stack) = Stack::start("accept", domain, true, &["--exit-at-goal"]) else {
        return;
    };
    // The 3D panel's publish, over the legacy subprotocol (Lichtblick's).
    let got = stack.npm(
        "publish_goal.cjs",
        &[
            "/goal_pose",
            "odom",
            "2.0",
            "0.0",
            "0.0",
            "--until",
            "reached",
            "--wait",
            "90",
        ],
        Duration::from_secs(100),
    );
    let got = &got[0];
    assert_eq!(got["protocol"], "foxglove.websocket.v1", "{got}");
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
    let s = statuses(got);
    assert_eq!(s.len(), 2, "accepted, then reached: {got}");
    assert_eq!(s[0].0, 0, "{got}");
    assert!(
        s[0].1.contains("accepted: (2.00, 0.00)") && s[0].1.ends_with(" in odom"),
        "{got}"
    );
    assert_eq!(s[1].0, 0, "{got}");
    assert!(s[1].1.contains("reached after"), "{got}");
    // The figure the README quotes (run with --nocapture to see it).
    eprintln!("live view goal: {}", s[1].1);
    // sim serve saw its robot stand at the goal (and ended, 0).
    let sim = wait_exit(&mut stack.sim.0, Duration::from_secs(20));
    assert!(sim.is_some_and(|s| s.success()), "sim serve: {sim:?}");

    // A viewer that comes now, over foxglove.sdk.v1, still gets the mounts
    // (sent once, at the start) and the goal (sent once).
    let late = stack.npm(
        "client.cjs",
        &["--protocol", "foxglove.sdk.v1", "/tf_static", "/goal_pose"],
        Duration::from_secs(40),
    );
    assert_eq!(late.len(), 2, "{late:?}");
    let of = |topic: &str| {
        late.iter()
            .find(|l| l["channel"]["topic"] == topic)
            .unwrap_or_else(|| panic!("no {topic} in {late:?}"))
    };
    assert_eq!(of("/tf_static")["protocol"], "foxglove.sdk.v1");
    let tf: msgs::TfMessage =
        cdr::decode(&payload(of("/tf_static")), "tf2_msgs/msg/TFMessage").expect("decodes");
    assert!(
        tf.transforms.iter().any(|t| t.child_frame_id == "laser"),
        "the lidar's mount: {tf:?}"
    );
    let goal: msgs::PoseStamped =
        cdr::decode(&payload(of("/goal_pose")), "geometry_msgs/msg/PoseStamped").expect("decodes");
    assert_eq!(goal.header.frame_id, "odom");
    assert_eq!((goal.pose.position.x, goal.pose.position.y), (2.0, 0.0));

    let (report, log) = stack.finish();
    assert_eq!(report["reached_goal"], true, "{report}");
    assert_eq!(report["collisions"], 0, "{report}");
    let (x, y) = final_pose(&report);
    assert!((x - 2.0).hypot(y) < 0.3, "the robot is at ({x:.2}, {y:.2})");
    assert!(log.contains("new goal (live view): (2.00, 0.00)"), "{log}");
    assert!(log.contains("goal reached (live view"), "{log}");
    stack.done();
}

#[test]
fn without_accept_goals_the_viewers_goal_is_refused_and_the_robot_stays() {
    let domain = 215 + std::process::id() % 15;
    let Some(mut stack) = Stack::start("refuse", domain, false, &[]) else {
        return;
    };
    let got = stack.npm(
        "publish_goal.cjs",
        &["/goal_pose", "odom", "2.0", "0.0", "0.0", "--wait", "5"],
        Duration::from_secs(30),
    );
    let got = &got[0];
    assert_eq!(got["capabilities"], serde_json::json!([]), "{got}");
    let s = statuses(got);
    // The advertise and the message, each refused, saying how to allow it.
    assert_eq!(s.len(), 2, "{got}");
    for (level, message) in &s {
        assert_eq!(*level, 2, "{got}");
        assert!(
            message.contains("client publishing is not enabled")
                && message.contains("live.accept_goals = true"),
            "{got}"
        );
    }
    // The robot had seconds to move; it did not.
    std::thread::sleep(Duration::from_secs(3));
    let (report, log) = stack.finish();
    assert_eq!(report["reached_goal"], false, "{report}");
    let (x, y) = final_pose(&report);
    assert!(x.hypot(y) < 0.01, "the robot moved to ({x:.3}, {y:.3})");
    assert!(!log.contains("new goal"), "{log}");
    stack.done();
}
