//! `convoi sim serve`'s ending: with `--exit-at-goal` it exits 1 when the
//! robot did not stop at the goal (nobody drives it here), and SIGINT or
//! SIGTERM end it like `--duration`, with its summary and `--report`
//! written. DDS on loopback, in a namespace of its own so that no other
//! test's `convoi run` reads its topics.

mod common;

use common::dds::set_config_key;
use common::{Reap, loopback_config};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn setup(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("convoi-sim-exit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = loopback_config(&dir);
    set_config_key(&config, "ros", "namespace", "\"/convoi_sim_exit_test\"");
    (dir, config)
}

/// `convoi sim serve --config CONFIG --report dir/sim.json ARGS`, stdout and
/// stderr into `dir/sim.log`.
fn sim_serve(dir: &Path, config: &Path, args: &[&str]) -> Reap {
    let log = std::fs::File::create(dir.join("sim.log")).expect("log file");
    Reap(
        Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args(["sim", "serve", "--config"])
            .arg(config)
            .arg("--report")
            .arg(dir.join("sim.json"))
            .args(args)
            .env("ROS_DOMAIN_ID", (20 + std::process::id() % 30).to_string())
            .env("NO_COLOR", "1")
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .expect("start convoi sim serve"),
    )
}

fn wait_exit(sim: &mut Reap, limit: Duration) -> Option<std::process::ExitStatus> {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if let Ok(Some(s)) = sim.0.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

fn report(dir: &Path, log: &str) -> Value {
    let text = std::fs::read_to_string(dir.join("sim.json"))
        .unwrap_or_else(|e| panic!("no --report ({e})\n{log}"));
    serde_json::from_str(&text).expect("report JSON")
}

#[test]
fn exit_at_goal_exits_1_when_the_goal_was_not_reached() {
    let (dir, config) = setup("not-reached");
    let mut sim = sim_serve(&dir, &config, &["--exit-at-goal", "--duration", "2"]);
    let status = wait_exit(&mut sim, Duration::from_secs(60)).expect("sim serve ends");
    let log = std::fs::read_to_string(dir.join("sim.log")).unwrap();
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(
        log.contains("goal not reached after 2.0 s (ended by --duration)")
            && log.contains("--exit-at-goal: the robot did not stop at the goal"),
        "{log}"
    );
    let r = report(&dir, &log);
    assert_eq!(r["reached_goal"], false, "{r}");
    assert_eq!(r["ended"], "--duration", "{r}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sends `signal` once sim serve publishes; it ends with its summary and
/// report, exit `code`.
fn a_signal_ends_it_with_summary_and_report(
    name: &str,
    args: &[&str],
    signal: libc::c_int,
    signal_name: &str,
    code: i32,
) {
    let (dir, config) = setup(name);
    let mut sim = sim_serve(&dir, &config, args);
    let deadline = Instant::now() + Duration::from_secs(60);
    let log = || std::fs::read_to_string(dir.join("sim.log")).unwrap_or_default();
    while !log().contains("driving from") {
        assert!(
            Instant::now() < deadline && matches!(sim.0.try_wait(), Ok(None)),
            "sim serve did not start\n{}",
            log()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: kill(2) on our own child's pid, which has not been reaped yet.
    unsafe {
        libc::kill(sim.0.id() as libc::pid_t, signal);
    }
    let status = wait_exit(&mut sim, Duration::from_secs(15));
    let log = log();
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(code),
        "{status:?}\n{log}"
    );
    assert!(
        log.contains("goal not reached after")
            && log.contains(&format!("(ended by {signal_name})")),
        "no summary:\n{log}"
    );
    let r = report(&dir, &log);
    assert_eq!(r["ended"], signal_name, "{r}");
    assert!(r["duration_s"].as_f64().unwrap_or(0.0) > 0.0, "{r}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_ends_it_with_its_summary_and_report() {
    a_signal_ends_it_with_summary_and_report(
        "sigint",
        &["--duration", "120"],
        libc::SIGINT,
        "SIGINT",
        0,
    );
}

#[test]
fn sigterm_before_the_goal_with_exit_at_goal_exits_1_with_its_report() {
    a_signal_ends_it_with_summary_and_report(
        "sigterm",
        &["--exit-at-goal", "--duration", "120"],
        libc::SIGTERM,
        "SIGTERM",
        1,
    );
}
