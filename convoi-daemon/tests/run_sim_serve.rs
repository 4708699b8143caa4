//! `convoi run` against `convoi sim serve` over DDS on loopback: the daemon
//! drives the simulated robot to the goal of the default scenario without a
//! collision, speaks sd_notify to a socket the test binds (READY=1 after the
//! first plan, WATCHDOG=1 while the control thread runs, STATUS=, STOPPING=1),
//! and exits 0 on SIGTERM; a broken config exits 78.

mod common;

use common::{Reap, in_section, loopback_config, shipped_turtlebot};
use std::os::unix::net::UnixDatagram;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn wait_exit(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

#[test]
fn run_drives_sim_serve_to_the_goal_and_speaks_sd_notify() {
    let dir = std::env::temp_dir().join(format!("convoi-run-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = loopback_config(&dir);
    let domain = (100 + std::process::id() % 50).to_string();
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).expect("bind NOTIFY_SOCKET");
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let report = dir.join("sim.json");
    let mut sim = Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args([
                "sim",
                "serve",
                "--exit-at-goal",
                "--duration",
                "150",
                "--config",
            ])
            .arg(&config)
            .arg("--report")
            .arg(&report)
            .env("ROS_DOMAIN_ID", &domain)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start convoi sim serve"),
    );
    let mut run = Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args(["run", "--config"])
            .arg(&config)
            .env("ROS_DOMAIN_ID", &domain)
            .env("NOTIFY_SOCKET", &socket_path)
            .env("WATCHDOG_USEC", "1000000")
            .env_remove("WATCHDOG_PID")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start convoi run"),
    );
    // Collect notifications while the simulated robot drives (bounded: 160 s).
    let mut messages = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(160);
    let mut buf = [0u8; 4096];
    let sim_status = loop {
        if let Ok(n) = socket.recv(&mut buf) {
            messages.push((
                Instant::now(),
                String::from_utf8_lossy(&buf[..n]).into_owned(),
            ));
        }
        if let Ok(Some(s)) = sim.0.try_wait() {
            break Some(s);
        }
        if Instant::now() > deadline {
            break None;
        }
    };
    assert!(
        sim_status.is_some_and(|s| s.success()),
        "sim serve did not finish in time"
    );
    // SIGTERM: zero twist, tasks stopped, exit 0.
    let pid = run.0.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let end = Instant::now() + Duration::from_secs(10);
    while Instant::now() < end {
        if let Ok(n) = socket.recv(&mut buf) {
            messages.push((
                Instant::now(),
                String::from_utf8_lossy(&buf[..n]).into_owned(),
            ));
        }
        if let Ok(Some(_)) = run.0.try_wait() {
            break;
        }
    }
    let status =
        wait_exit(&mut run.0, Duration::from_secs(5)).expect("convoi run exits after SIGTERM");
    let mut stderr = String::new();
    if let Some(mut e) = run.0.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    assert_eq!(
        status.code(),
        Some(0),
        "exit status after SIGTERM; stderr:\n{stderr}"
    );

    // Its last line has the shape README.md shows (the figures are a run's).
    let mut sim_out = String::new();
    if let Some(mut o) = sim.0.stdout.take() {
        use std::io::Read;
        let _ = o.read_to_string(&mut sim_out);
    }
    let shown = common::readme::sim_serve_line("convoi sim serve: goal reached");
    assert!(
        sim_out
            .lines()
            .any(|l| common::readme::shape(l) == common::readme::shape(&shown)),
        "no line shaped as README.md's {shown:?} in:\n{sim_out}"
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("sim report")).unwrap();
    assert_eq!(result["reached_goal"], true, "{result}");
    assert_eq!(result["collisions"], 0, "{result}");
    assert!(
        result["twists_received"].as_u64().unwrap() > 100,
        "{result}"
    );

    let texts: Vec<&str> = messages.iter().map(|(_, m)| m.as_str()).collect();
    let ready = texts.iter().position(|m| m.contains("READY=1"));
    assert!(ready.is_some(), "no READY=1 in {texts:?}");
    // Pings at half the 1 s interval while the control thread runs.
    let pings: Vec<Instant> = messages
        .iter()
        .filter(|(_, m)| m.contains("WATCHDOG=1"))
        .map(|(t, _)| *t)
        .collect();
    let drive = result["duration_s"].as_f64().unwrap();
    assert!(
        pings.len() as f64 >= drive * 1.5,
        "{} WATCHDOG=1 in {drive:.0} s of driving",
        pings.len()
    );
    let longest_gap = pings.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    assert!(
        longest_gap < Duration::from_millis(1000),
        "a {longest_gap:?} gap between pings"
    );
    assert!(
        texts.iter().any(|m| m.starts_with("STATUS=dwa: ")),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|m| m.contains("STOPPING=1")),
        "no STOPPING=1"
    );
    assert!(stderr.contains("real time: SCHED_FIFO"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_broken_config_exits_78_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("convoi-run-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = shipped_turtlebot(&dir, |t| {
        in_section(&t, "planner", "rate_hz = -3.0\n").replace("rate_hz = 10.0\n", "")
    });
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["run", "--config"])
        .arg(&config)
        .output()
        .expect("run convoi run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains("planner.rate_hz"), "{stderr}");
    // vlm.required without a key is a config error too, said before DDS opens.
    let config = shipped_turtlebot(&dir, |t| {
        in_section(&t, "vlm", "required = true\n").replace(
            "api_key_env = \"OPENAI_API_KEY\"",
            "api_key_env = \"CONVOI_TEST_NO_SUCH_KEY\"",
        )
    });
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["run", "--config"])
        .arg(&config)
        .env_remove("CONVOI_TEST_NO_SUCH_KEY")
        .env_remove("CREDENTIALS_DIRECTORY")
        .output()
        .expect("run convoi run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains("vlm.required"), "{stderr}");
    assert!(
        !stderr.contains("joined domain"),
        "DDS was opened: {stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_stops_for_faults_sim_serve_injects_and_drives_on_after_them() {
    let dir = std::env::temp_dir().join(format!("convoi-run-sim-faults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = loopback_config(&dir);
    let domain = (50 + std::process::id() % 50).to_string();
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).expect("bind NOTIFY_SOCKET");
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let report = dir.join("sim.json");
    let mut sim = Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args([
                "sim",
                "serve",
                "--exit-at-goal",
                "--duration",
                "150",
                "--fault",
                "lidar_nan@5-9",
                "--fault",
                "lidar_wrong_frame@12-15",
                "--config",
            ])
            .arg(&config)
            .arg("--report")
            .arg(&report)
            .env("ROS_DOMAIN_ID", &domain)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start convoi sim serve"),
    );
    let mut run = Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args(["run", "--config"])
            .arg(&config)
            .env("ROS_DOMAIN_ID", &domain)
            .env("NOTIFY_SOCKET", &socket_path)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start convoi run"),
    );
    let mut statuses = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(170);
    let mut buf = [0u8; 4096];
    let sim_status = loop {
        if let Ok(n) = socket.recv(&mut buf) {
            let m = String::from_utf8_lossy(&buf[..n]).into_owned();
            if let Some(s) = m.lines().find_map(|l| l.strip_prefix("STATUS=")) {
                statuses.push(s.to_string());
            }
        }
        if let Ok(Some(s)) = sim.0.try_wait() {
            break Some(s);
        }
        if Instant::now() > deadline {
            break None;
        }
    };
    let _ = Command::new("kill")
        .args(["-TERM", &run.0.id().to_string()])
        .status();
    let _ = wait_exit(&mut run.0, Duration::from_secs(10));
    let mut stderr = String::new();
    if let Some(mut e) = run.0.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(
        sim_status.is_some_and(|s| s.success()),
        "sim serve did not finish in time; convoi run said:\n{stderr}"
    );
    // Its last line has the shape README.md shows (the figures are a run's).
    let mut sim_out = String::new();
    if let Some(mut o) = sim.0.stdout.take() {
        use std::io::Read;
        let _ = o.read_to_string(&mut sim_out);
    }
    let shown = common::readme::sim_serve_line("convoi sim serve: goal reached");
    assert!(
        sim_out
            .lines()
            .any(|l| common::readme::shape(l) == common::readme::shape(&shown)),
        "no line shaped as README.md's {shown:?} in:\n{sim_out}"
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("sim report")).unwrap();
    assert_eq!(result["reached_goal"], true, "{result}");
    assert_eq!(result["collisions"], 0, "{result}");
    // The NaN scans: the status says there is no scan, then it drives again.
    let nan = statuses
        .iter()
        .position(|s| s.contains("stopped: no scan"))
        .unwrap_or_else(|| panic!("no 'stopped: no scan' in {statuses:?}"));
    assert!(
        statuses[nan..].iter().any(|s| s.contains("driving")),
        "{statuses:?}"
    );
    // The scans in the wrong frame: refused by name, then no recent scan.
    assert!(
        stderr.contains("laser_upside_down"),
        "the wrong frame is not named:\n{stderr}"
    );
    assert!(
        statuses
            .iter()
            .any(|s| s.contains("stopped: no recent scan")),
        "{statuses:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether this process has any effective capability (root in most
/// containers), read from /proc/self/status.
fn has_capabilities() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("CapEff:").map(|v| v.trim().to_string()))
        })
        .is_some_and(|v| v.chars().any(|c| c != '0'))
}

#[test]
fn the_plain_dwa_fallback_and_a_refused_sched_fifo_are_warnings() {
    let dir = std::env::temp_dir().join(format!("convoi-run-warn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // No camera and no key: plain DWA. SCHED_FIFO refused: RLIMIT_RTPRIO 0
    // and, where the test runs with capabilities, no CAP_SYS_NICE.
    let config = loopback_config(&dir);
    let domain = (150 + std::process::id() % 50).to_string();
    let mut cmd = Command::new("prlimit");
    cmd.args(["--rtprio=0", "--"]);
    if has_capabilities() {
        cmd.args([
            "setpriv",
            "--bounding-set",
            "-sys_nice",
            "--inh-caps",
            "-sys_nice",
            "--",
        ]);
    }
    let log = dir.join("run.log");
    let mut run = Reap(
        cmd.arg(env!("CARGO_BIN_EXE_convoi"))
            .args(["run", "--config"])
            .arg(&config)
            .env("ROS_DOMAIN_ID", &domain)
            .env("NO_COLOR", "1")
            .env_remove("OPENAI_API_KEY")
            .env_remove("CREDENTIALS_DIRECTORY")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).expect("log file"))
            .spawn()
            .expect("start convoi run under prlimit"),
    );
    // Both lines come at start-up, before any scan.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut text = String::new();
    while Instant::now() < deadline {
        text = std::fs::read_to_string(&log).unwrap_or_default();
        if text.contains("real time: SCHED_FIFO") && text.contains(": mode ") {
            break;
        }
        if let Ok(Some(s)) = run.0.try_wait() {
            panic!("convoi run ended ({s}) before logging its mode:\n{text}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    // prlimit and setpriv exec: the child is convoi itself.
    let _ = Command::new("kill")
        .args(["-TERM", &run.0.id().to_string()])
        .status();
    let _ = wait_exit(&mut run.0, Duration::from_secs(20));
    let line = |what: &str| {
        text.lines()
            .find(|l| l.contains(what))
            .unwrap_or_else(|| panic!("no {what:?} in:\n{text}"))
            .to_string()
    };
    let mode = line("convoi_daemon::robot::active: mode dwa");
    assert!(mode.contains(" WARN "), "{mode}");
    assert!(mode.contains("no camera"), "{mode}");
    let rt = line("real time: SCHED_FIFO");
    assert!(rt.contains("SCHED_FIFO refused ("), "{rt}");
    assert!(rt.contains(" WARN "), "{rt}");
    let _ = std::fs::remove_dir_all(&dir);
}
