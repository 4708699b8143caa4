//! However `convoi run` stops while the robot drives, its last twist is
//! zero: SIGHUP (a dropped ssh session) and SIGQUIT go through deactivate
//! like SIGTERM (zero twist three times, the recording closed with its
//! summary, exit 0), and a panic in the control thread or in the cmd_vel
//! thread itself ends in zero twists too (exit 70), as does one in the main
//! thread (exit 101). The robot is the Cyclone
//! DDS peer (`tests/dds/peer.py`), on loopback; the panics are injected with
//! the debug-build-only `CONVOI_DEBUG_PANIC=THREAD@SECONDS`
//! (`robot/panic_stop.rs`).

mod common;

use common::bag::{only_recording, read_with_python};
use common::dds::{
    PeerEnv, Reaped, domain, report_twists, robot_config, set_config_key, start_convoi, start_peer,
    test_dir,
};
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, Instant};

/// The linear speeds in the peer's once-a-second progress lines (`cmd=(v,w)`).
fn commanded_speeds(peer: &Reaped) -> Vec<f64> {
    peer.log_text()
        .lines()
        .filter_map(|l| l.split_once("cmd=(")?.1.split_once(',')?.0.parse().ok())
        .collect()
}

/// Waits (at most 40 s) until the peer reports the robot driving at more
/// than 0.1 m/s.
fn wait_until_driving(peer: &mut Reaped, convoi: &mut Reaped) {
    let deadline = Instant::now() + Duration::from_secs(40);
    while !commanded_speeds(peer).iter().any(|&v| v > 0.1) {
        assert!(
            Instant::now() < deadline && convoi.running() && peer.running(),
            "the robot is not driving\n{}{}",
            peer.log_tail(10),
            convoi.log_tail(30)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Ends the peer (SIGTERM: it writes its report) a moment after convoi
/// exited, and returns the twists it received, `(t, v, w)`.
fn peer_twists(mut peer: Reaped, dir: &Path, convoi: &Reaped) -> Vec<(f64, f64, f64)> {
    std::thread::sleep(Duration::from_secs(1));
    let status = peer.terminate(Duration::from_secs(15));
    let text = std::fs::read_to_string(dir.join("peer.json")).unwrap_or_else(|e| {
        panic!(
            "no peer report ({e}); peer exit {status:?}\n{}{}",
            peer.log_tail(15),
            convoi.log_tail(30)
        )
    });
    let report: Value = serde_json::from_str(&text).expect("peer report JSON");
    report_twists(&report)
}

/// The robot drove, and the last twist it received is zero. (Of the three
/// zero twists the peer may see fewer: cmd_vel keeps the last 1, so a
/// newer one can supersede one not yet sent.)
fn assert_left_standing(twists: &[(f64, f64, f64)], context: &str) {
    assert!(
        twists.iter().any(|t| t.1 > 0.1),
        "the robot never drove: {twists:?}\n{context}"
    );
    let last = twists.last().expect("twists");
    assert!(
        last.1.abs() <= 1e-6 && last.2.abs() <= 1e-6,
        "the last twist is not zero: {:?}\n{context}",
        &twists[twists.len().saturating_sub(5)..]
    );
}

/// Sends `signal` to convoi while the robot drives: exit 0, zero twists,
/// the recording closed with its summary.
fn a_stop_signal_stops_the_robot(name: &str, index: u16, signal: libc::c_int, signal_name: &str) {
    let env = PeerEnv::get();
    let dir = test_dir(name);
    let config = robot_config(&dir, "none", None);
    let recordings = dir.join("recordings");
    set_config_key(
        &config,
        "record",
        "directory",
        &format!("{:?}", recordings.display().to_string()),
    );
    let d = domain(index);
    let mut convoi = start_convoi(&dir, &config, d, &[]);
    let mut peer = start_peer(&env, &dir, d, 60.0, &["--goal", "20,0"]);
    wait_until_driving(&mut peer, &mut convoi);
    // SAFETY: kill(2) on our own child's pid, which has not been reaped yet.
    unsafe {
        libc::kill(convoi.child.id() as libc::pid_t, signal);
    }
    let status = convoi.wait_for(Duration::from_secs(15));
    let context = convoi.log_tail(30);
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(0),
        "convoi run after {signal_name}: {status:?}\n{context}"
    );
    let log = convoi.log_text();
    assert!(
        log.contains(&format!("{signal_name}: deactivating")) && log.contains("recording finished"),
        "{context}"
    );
    let twists = peer_twists(peer, &dir, &convoi);
    assert_left_standing(&twists, &context);
    let report = read_with_python(&only_recording(&recordings));
    assert_eq!(report["truncated"], false, "no summary: {report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sighup_deactivates_like_sigterm() {
    a_stop_signal_stops_the_robot("sighup", 16, libc::SIGHUP, "SIGHUP");
}

#[test]
fn sigquit_deactivates_like_sigterm() {
    a_stop_signal_stops_the_robot("sigquit", 17, libc::SIGQUIT, "SIGQUIT");
}

/// Panics `thread` (debug builds' `CONVOI_DEBUG_PANIC`) 8 s after
/// activation, while the robot drives: zero twists, exit `code`, the panic
/// named.
fn a_panic_stops_the_robot(name: &str, index: u16, thread: &str, thread_name: &str, code: i32) {
    if !cfg!(debug_assertions) {
        panic!("CONVOI_DEBUG_PANIC is read by debug builds only: run this test without --release");
    }
    let env = PeerEnv::get();
    let dir = test_dir(name);
    let config = robot_config(&dir, "none", None);
    let d = domain(index);
    let inject = format!("{thread}@8");
    let mut convoi = start_convoi(&dir, &config, d, &[("CONVOI_DEBUG_PANIC", &inject)]);
    let mut peer = start_peer(&env, &dir, d, 60.0, &["--goal", "20,0"]);
    wait_until_driving(&mut peer, &mut convoi);
    let status = convoi.wait_for(Duration::from_secs(30));
    let context = convoi.log_tail(30);
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(code),
        "convoi run after a panic in {thread_name}: {status:?}\n{context}"
    );
    let log = convoi.log_text();
    assert!(
        log.contains(&format!("thread {thread_name} panicked at ")),
        "{context}"
    );
    // The main thread unwinds instead of deactivating.
    assert_eq!(
        log.contains("a panic: deactivating"),
        thread != "main",
        "{context}"
    );
    let twists = peer_twists(peer, &dir, &convoi);
    assert_left_standing(&twists, &context);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_panic_in_the_control_thread_leaves_the_robot_standing() {
    a_panic_stops_the_robot("panic-control", 18, "control", "convoi-control", 70);
}

#[test]
fn a_panic_in_the_cmd_vel_thread_leaves_the_robot_standing() {
    a_panic_stops_the_robot("panic-cmd-vel", 19, "cmd_vel", "convoi-cmd-vel", 70);
}

/// The main thread (status loop) unwinds: the hook stopped the cmd_vel
/// thread first, Rust's exit code for a panic is 101.
#[test]
fn a_panic_in_the_main_thread_leaves_the_robot_standing() {
    a_panic_stops_the_robot("panic-main", 15, "main", "main", 101);
}
