//! Issue #24's ROS conventions, end to end: what `rqt_robot_monitor` and
//! `rqt_console` show of `convoi run`, read by the rclpy peer
//! `tests/ros/monitor_peer.py` (ROS 2 Jazzy's rclpy on Fast DDS, from the
//! PyPI wheels): `/diagnostics` with every part named, the scan's status
//! going WARN when `sim serve`'s lidar stops (a dropout, then sim serve's
//! exit at the goal) and OK when it is back; `/rosout` with convoi's log
//! lines (the scan stale and back, the goal reached); and a normal run's
//! stderr without RustDDS's and ros2-client's noise.
//!
//! All three processes run in a network namespace of their own with only
//! `lo` (Fast DDS is not pinned to loopback otherwise; needs root), convoi on
//! loopback in plain DWA (no camera, no VLM), recording to a temporary
//! directory.
//!
//! Needs `CONVOI_ROS_PYTHON` and `CONVOI_ROS_PEER_DIR`
//! (scripts/ros-test-env.sh, sourced by scripts/test-all); fails without
//! them unless `CONVOI_SKIP_MISSING_TEST_ENV=1`.

mod common;

use common::netns::Netns;
use common::process::{sigterm, wait_exit};
use common::{Reap, loopback_config, test_env_path};
use serde_json::Value;
use std::time::{Duration, Instant};

/// An empty room, 14 m × 14 m, the robot at its centre facing +x, the goal
/// 5 m ahead (some 20 s of driving: room for a dropout on the way).
fn room() -> String {
    common::rooms::empty_room(
        "monitor_room",
        "An empty room for the /diagnostics and /rosout test.",
        7.0,
        5.0,
    )
}

/// The lidar drops out from 12 s to 16 s of sim time (after convoi is
/// ready and the peer listens, before the goal).
const DROPOUT: &str = "lidar_dropout@12-16";

/// What convoi logs once it plans on scans.
const READY_LINE: &str = "first scan planned on: ready";

/// The lines issue #24 calls noise: none may be in a normal run's stderr.
const NOISE: [&str; 4] = [
    "try_send_to_locator: Message size",
    "Cannot remove Reader",
    "Cannot notify spin task to stop",
    "Write timed out",
];

/// Every part `/diagnostics` reports on, in order.
const PARTS: [&str; 8] = [
    "convoi: control",
    "convoi: scan",
    "convoi: odometry",
    "convoi: camera",
    "convoi: VLM",
    "convoi: CLIP",
    "convoi: recorder",
    "convoi: live view",
];

fn median(mut v: Vec<f64>) -> f64 {
    assert!(!v.is_empty(), "no values");
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The scan's status in each `/diagnostics` array: (peer time, level, message).
fn scan_statuses(diagnostics: &[&Value]) -> Vec<(f64, u64, String)> {
    diagnostics
        .iter()
        .filter_map(|d| {
            let s = d["status"]
                .as_array()?
                .iter()
                .find(|s| s["name"] == "convoi: scan")?;
            Some((
                d["t"].as_f64()?,
                s["level"].as_u64()?,
                s["message"].as_str()?.to_string(),
            ))
        })
        .collect()
}

/// The scan's levels with repeats collapsed: `[1, 0, 1, 0, 1]` for none
/// yet, receiving, stale, back, stale.
fn level_changes(scan: &[(f64, u64, String)]) -> Vec<u64> {
    let mut out: Vec<u64> = Vec::new();
    for (_, level, _) in scan {
        if out.last() != Some(level) {
            out.push(*level);
        }
    }
    out
}

/// `convoi run` drives `sim serve`'s robot to its goal through a lidar
/// dropout, sim serve exits at the goal, convoi is stopped by SIGTERM; the
/// rclpy peer listens throughout.
#[test]
fn rclpy_sees_diagnostics_go_warn_when_the_scan_stops_and_convoi_s_log_on_rosout() {
    let Some(python) = test_env_path("CONVOI_ROS_PYTHON") else {
        return;
    };
    let Some(peer_dir) = test_env_path("CONVOI_ROS_PEER_DIR") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("convoi-monitor-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, room()).unwrap();
    let sim_config = loopback_config(&dir.join("sim"));
    let run_config = loopback_config(&dir.join("run"));
    let ns = Netns::new("monitor");
    let domain = "43";
    let file = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    let mut sim = Reap(
        ns.command(env!("CARGO_BIN_EXE_convoi"))
            .args(["sim", "serve", "--duration", "120", "--exit-at-goal"])
            .args(["--fault", DROPOUT, "--scenario"])
            .arg(&scenario)
            .arg("--config")
            .arg(&sim_config)
            .env("ROS_DOMAIN_ID", domain)
            // The default filter: what a user's journal gets.
            .env_remove("RUST_LOG")
            .stdout(file("sim.out"))
            .stderr(file("sim.err"))
            .spawn()
            .expect("start convoi sim serve"),
    );
    let mut run = Reap(
        ns.command(env!("CARGO_BIN_EXE_convoi"))
            .args(["run", "--config"])
            .arg(&run_config)
            .arg("--record")
            .arg(dir.join("rec"))
            .env("ROS_DOMAIN_ID", domain)
            .env_remove("RUST_LOG")
            .env_remove("NOTIFY_SOCKET")
            .stdout(file("run.out"))
            .stderr(file("run.err"))
            .spawn()
            .expect("start convoi run"),
    );
    let deadline = Instant::now() + Duration::from_secs(40);
    while !read("run.err").contains(READY_LINE) {
        let gone = run.0.try_wait().ok().flatten().is_some();
        assert!(
            !gone && Instant::now() < deadline,
            "convoi did not get ready:\n{}\nsim serve:\n{}",
            read("run.err"),
            read("sim.err")
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut peer = ns
        .command(&python)
        .arg(peer_dir.join("monitor_peer.py"))
        .args([
            "--duration",
            "75",
            "--until",
            "goal reached",
            "--linger",
            "5",
        ])
        .args(["--status", "/convoi/status"])
        .env("ROS_DOMAIN_ID", domain)
        .stdout(file("peer.out"))
        .stderr(file("peer.err"))
        .spawn()
        .expect("start monitor_peer.py");
    let peer_status = wait_exit(&mut peer, Duration::from_secs(90));
    if peer_status.is_none() {
        let _ = peer.kill();
        let _ = peer.wait();
    }
    // sim serve ended by itself at the goal; convoi stops on SIGTERM.
    let sim_status = wait_exit(&mut sim.0, Duration::from_secs(20));
    sigterm(&run.0);
    let run_status = wait_exit(&mut run.0, Duration::from_secs(20));
    let (run_err, sim_err, out) = (read("run.err"), read("sim.err"), read("peer.out"));
    let context = format!(
        "peer: {peer_status:?}\n{}\nconvoi run ({run_status:?}):\n{run_err}\nsim serve \
         ({sim_status:?}):\n{}{sim_err}",
        read("peer.err"),
        read("sim.out")
    );
    assert!(peer_status.is_some_and(|s| s.success()), "{context}");
    assert!(
        sim_status.is_some_and(|s| s.success()),
        "sim serve did not end at the goal\n{context}"
    );
    assert!(run_status.is_some_and(|s| s.success()), "{context}");
    let events: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}\n{context}")))
        .collect();
    let of = |kind: &str| -> Vec<&Value> { events.iter().filter(|e| e["event"] == kind).collect() };
    let diagnostics = of("diagnostics");
    let rosout: Vec<&Value> = of("rosout")
        .into_iter()
        .filter(|l| l["name"] == "convoi")
        .collect();

    // /diagnostics: once a second, every part named, in order.
    assert!(
        diagnostics.len() >= 10,
        "{} arrays\n{context}",
        diagnostics.len()
    );
    let gaps: Vec<f64> = diagnostics
        .windows(2)
        .map(|w| w[1]["t"].as_f64().unwrap() - w[0]["t"].as_f64().unwrap())
        .collect();
    let gap = median(gaps.clone());
    assert!(
        (0.8..=1.2).contains(&gap),
        "median gap {gap:.3} s: {gaps:?}"
    );
    for d in &diagnostics {
        let names: Vec<&str> = d["status"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, PARTS, "{d}");
    }
    let first = &diagnostics[0]["status"];
    let part = |name: &str| {
        first
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name)
            .unwrap()
            .clone()
    };
    // Plain DWA: the VLM says why at WARN; the recorder records.
    assert_eq!(part("convoi: VLM")["level"], 1, "{first}");
    assert_eq!(part("convoi: recorder")["level"], 0, "{first}");
    assert!(part("convoi: recorder")["values"]["disk_free_mb"].is_string());
    assert!(part("convoi: control")["values"]["sched_fifo"].is_string());
    assert_eq!(part("convoi: scan")["hardware_id"], "/scan");

    // The scan: OK, WARN (stale) in the dropout, OK again, WARN once sim
    // serve exited.
    let scan = scan_statuses(&diagnostics);
    let changes = level_changes(&scan);
    let from_ok = changes
        .iter()
        .position(|&l| l == 0)
        .unwrap_or_else(|| panic!("the scan never OK: {scan:?}"));
    assert_eq!(
        changes[from_ok..],
        [0, 1, 0, 1],
        "the scan's levels: {scan:?}"
    );
    let stale: Vec<_> = scan.iter().filter(|s| s.1 == 1).collect();
    // Each WARN says why: the scan's age, or — in the report where the scan
    // is back but the control thread has not yet planned on it — the
    // control thread's own words, as on the status topic.
    assert!(
        stale
            .iter()
            .all(|s| s.2.starts_with("stale: no scan for ") || s.2 == "stopped: no recent scan"),
        "{stale:?}"
    );
    // The dropout's WARN lasted about its 4 s (one report more or less).
    let warn_runs: Vec<usize> = {
        let mut runs = Vec::new();
        let mut n = 0;
        for s in &scan[from_ok..] {
            if s.1 == 1 {
                n += 1;
            } else if n > 0 {
                runs.push(n);
                n = 0;
            }
        }
        runs
    };
    assert!(
        warn_runs.first().is_some_and(|&n| (2..=6).contains(&n)),
        "WARN reports in the dropout: {warn_runs:?}"
    );

    // /rosout: convoi's lines at INFO with their source, the stale, the
    // back and the goal reached among them.
    let line = |text: &str| {
        rosout
            .iter()
            .find(|l| l["msg"].as_str().unwrap().contains(text))
            .unwrap_or_else(|| panic!("no /rosout line with {text:?}\n{context}"))
    };
    let reached = line("goal reached");
    assert_eq!(reached["level"], 20, "{reached}");
    assert!(
        reached["file"].as_str().unwrap().ends_with("goals.rs"),
        "{reached}"
    );
    assert_eq!(reached["function"], "convoi_daemon::robot::goals");
    assert!(reached["line"].as_u64().unwrap() > 0);
    let stale_line = line("scan stale on /scan");
    assert_eq!(stale_line["level"], 20);
    assert!(line("scan back on /scan")["t"].as_f64() >= stale_line["t"].as_f64());
    // The lines of before the peer joined came too (transient local).
    assert!(line(READY_LINE)["level"] == 20);
    // The same lines in the journal.
    for text in ["scan stale on /scan", "scan back on /scan", "goal reached"] {
        assert!(run_err.contains(text), "no {text:?} on stderr\n{context}");
    }
    // The status reached the late Fast DDS reader.
    assert!(!of("status").is_empty(), "no status\n{context}");

    // No noise in either process's stderr, and nothing from the DDS stack.
    for (who, text) in [("convoi run", &run_err), ("sim serve", &sim_err)] {
        for noise in NOISE {
            assert!(!text.contains(noise), "{who} logged {noise:?}:\n{text}");
        }
        let dds: Vec<&str> = text
            .lines()
            .filter(|l| l.contains(" rustdds::") || l.contains(" ros2_client::"))
            .collect();
        assert!(dds.is_empty(), "{who}'s DDS lines: {dds:#?}");
    }
    // What the peer saw, for README: each change of the scan's level, then
    // convoi's /rosout lines.
    let mut last = None;
    for (t, level, message) in &scan {
        if last != Some(*level) {
            eprintln!("{t:7.2} s  convoi: scan  level {level}  {message:?}");
            last = Some(*level);
        }
    }
    for l in &rosout {
        eprintln!(
            "{:7.2} s  /rosout [{}] [{}]: {}",
            l["t"].as_f64().unwrap_or(0.0),
            l["level"],
            l["name"].as_str().unwrap_or(""),
            l["msg"].as_str().unwrap_or("")
        );
    }
    eprintln!(
        "{} /diagnostics arrays, median gap {gap:.3} s; scan levels {changes:?}, WARN runs \
         {warn_runs:?}; {} /rosout lines from convoi",
        diagnostics.len(),
        rosout.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
