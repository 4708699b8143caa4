//! Floods into `convoi run` over DDS on loopback (issue #14; the figures are
//! in docs/floods.md, from scripts/measure-floods.sh): the robot is
//! `tests/dds/flood.py` on Eclipse Cyclone DDS, driving convoi with odometry,
//! a goal and scans, and for 10 s writing scans at 10 kHz, every tenth one in
//! a wrong frame, or 20 MB camera frames at 5 Hz. Nothing here is timed (the
//! machine is noisy): convoi stays alive and exits 0 on SIGTERM, its memory
//! stays below a bound, twists keep coming during the flood; for the scans,
//! the status counts the flood (scans received, wrong-frame ones dropped)
//! and the wrong frame is logged once, not once per message. The floods run
//! one at a time.
//!
//! Needs `CONVOI_DDS_PYTHON` and `CONVOI_DDS_PEER_DIR` (scripts/test-all
//! sources scripts/dds-test-env.sh); without them the test fails.

mod common;

use common::dds::{
    PeerEnv, Reaped, robot_config, start_convoi, test_dir, use_clip_test_models, vlm_section,
};
use common::http::{openai_body, serve_for};
use serde_json::Value;
use std::fs::File;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Duration;

/// Above the domains `common::dds::domain` gives the test files in use
/// (150 + 20 × k + index, index ≤ 13), below scripts/measure-floods.sh's 230.
const DOMAIN: u16 = 226;
/// The camera flood's domain.
const IMAGE_DOMAIN: u16 = 227;
/// One flood at a time: each would disturb the other's figures.
static ONE_FLOOD: Mutex<()> = Mutex::new(());
/// Seconds of driving before and after the flood.
const PRE: f64 = 4.0;
const POST: f64 = 3.0;
/// Seconds of flood.
const FLOOD: f64 = 10.0;
/// Scans per second the flood aims at.
const RATE: f64 = 10_000.0;
/// Every this many flood scans, one is in a wrong frame.
const BAD_EVERY: u64 = 10;
/// A bound on convoi's resident memory no flood of small messages should come
/// near (plain DWA runs at ~20 MB; a 10 kHz scan flood took it to ~45 MB).
const RSS_LIMIT_KB: u64 = 400 * 1024;
/// The bound under 20 MB camera frames at 5 Hz. convoi mode runs at
/// ~100 MB; RustDDS's topic cache (5 frames, resource limits) and its
/// reassembly budget (64 MiB a writer, third_party/) add at most ~170 MB:
/// 281 MB measured here (debug build). Without the RustDDS patch the lost
/// frames' reassembly buffers took this test's convoi to 935-1135 MB, though
/// the loaded machine's writer managed only 2 Hz (2.4 GB at 5 Hz in
/// docs/floods.md).
const IMAGE_RSS_LIMIT_KB: u64 = 600 * 1024;
/// The VLM stand-in's key variable.
const KEY_VAR: &str = "CONVOI_TEST_FLOOD_VLM_KEY";

/// A field of /proc/PID/status in kB (VmRSS, VmHWM), if the process is there.
fn proc_kb(pid: u32, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

/// `flood.py` with `flood_args` for PRE + FLOOD + POST s, logging to
/// `dir/flood.log`.
fn start_flood(env: &PeerEnv, dir: &Path, domain: u16, flood_args: &[String]) -> Reaped {
    let log = dir.join("flood.log");
    let file = File::create(&log).expect("create the flood log");
    let script = env.dir.join("flood.py");
    assert!(
        script.exists(),
        "{} is missing (CONVOI_DDS_PEER_DIR)",
        script.display()
    );
    let child = Command::new(&env.python)
        .arg(script)
        .args(["--domain", &domain.to_string()])
        .args(["--duration", &(PRE + FLOOD + POST).to_string()])
        .args(flood_args)
        .args(["--flood-start", &PRE.to_string()])
        .args(["--flood-end", &(PRE + FLOOD).to_string()])
        .arg("--report")
        .arg(dir.join("flood.json"))
        .env("CYCLONEDDS_URI", env.cyclone_uri())
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(file.try_clone().expect("log file"))
        .stderr(file)
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start flood.py: {e}"));
    Reaped {
        name: "flood.py".into(),
        child,
        log,
    }
}

/// What was seen of convoi while a flood ran.
struct Watched {
    /// The largest VmRSS sampled, kB.
    rss_max_kb: u64,
    /// How many samples were taken.
    samples: u32,
    /// VmHWM at the end of the flood, kB.
    hwm_kb: Option<u64>,
    /// The flood's report.
    report: Value,
    /// flood.py's and convoi's logs, for failure messages.
    logs: String,
}

/// Samples convoi's memory every 0.5 s while `flood` runs (at most the run's
/// length plus 60 s: a hung peer fails the test, it does not hang it), then
/// stops convoi with SIGTERM and checks that both ended well.
fn watch(convoi: &mut Reaped, mut flood: Reaped, dir: &Path) -> Watched {
    let pid = convoi.child.id();
    let mut rss_max_kb = 0;
    let mut samples = 0;
    let mut convoi_died = false;
    let limit = Duration::from_secs_f64(PRE + FLOOD + POST + 60.0);
    let started = std::time::Instant::now();
    let flood_status = loop {
        if let Ok(Some(s)) = flood.child.try_wait() {
            break Some(s);
        }
        if !convoi.running() {
            convoi_died = true;
            break None;
        }
        if let Some(kb) = proc_kb(pid, "VmRSS:") {
            rss_max_kb = rss_max_kb.max(kb);
            samples += 1;
        }
        if started.elapsed() > limit {
            break None;
        }
        std::thread::sleep(Duration::from_millis(500));
    };
    let hwm_kb = proc_kb(pid, "VmHWM:");
    let alive_after = convoi.running();
    let convoi_status = convoi.terminate(Duration::from_secs(15));
    let logs = format!("{}{}", flood.log_tail(12), convoi.log_tail(30));
    assert!(
        !convoi_died,
        "convoi run died during the flood ({:?}; RSS max {rss_max_kb} kB)\n{logs}",
        convoi.child.try_wait()
    );
    let Some(flood_status) = flood_status else {
        panic!("flood.py did not end within {limit:?}\n{logs}");
    };
    assert!(
        flood_status.success(),
        "flood.py exit {flood_status}\n{logs}"
    );
    assert!(
        alive_after,
        "convoi run was not running after the flood\n{logs}"
    );
    assert_eq!(
        convoi_status.and_then(|s| s.code()),
        Some(0),
        "convoi run did not exit 0 on SIGTERM\n{logs}"
    );
    let text = std::fs::read_to_string(dir.join("flood.json"))
        .unwrap_or_else(|e| panic!("no flood report ({e})\n{logs}"));
    let report: Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("flood report: {e}\n{logs}"));
    Watched {
        rss_max_kb,
        samples,
        hwm_kb,
        report,
        logs,
    }
}

fn u64_at(v: &Value, path: &[&str]) -> u64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_u64()
        .unwrap_or_else(|| panic!("no count at {path:?} in {v}"))
}

#[test]
fn a_scan_flood_is_taken_in_bounded_and_the_robot_keeps_driving() {
    let _one = ONE_FLOOD.lock().unwrap_or_else(|e| e.into_inner());
    let env = PeerEnv::get();
    let dir = test_dir("flood-scan");
    let config = robot_config(&dir, "none", None);
    let mut convoi = start_convoi(&dir, &config, DOMAIN, &[]);
    let flood_args = [
        "--flood".to_string(),
        "scan".into(),
        "--rate".into(),
        RATE.to_string(),
        "--bad-every".into(),
        BAD_EVERY.to_string(),
    ];
    let flood = start_flood(&env, &dir, DOMAIN, &flood_args);
    let Watched {
        rss_max_kb,
        samples,
        hwm_kb,
        report: r,
        logs,
    } = watch(&mut convoi, flood, &dir);
    let fl = &r["flood"];
    let during = &r["phases"]["during"];
    eprintln!(
        "scan flood: {} written ({} Hz, {} in a wrong frame); convoi during the flood: {}; \
         twists {}; RSS max {} MB over {samples} samples, VmHWM {:?} MB",
        fl["messages"],
        fl["achieved_hz"],
        fl["wrong_frame"],
        during["convoi"],
        during["twists"],
        rss_max_kb / 1024,
        hwm_kb.map(|k| k / 1024),
    );
    let ctx = format!(
        "flood {fl}\nduring {during}\nlast status {}\n{logs}",
        r["last_status"]
    );

    // Memory: bounded far below the limit, while flooding and at its peak.
    assert!(samples >= 3, "too few RSS samples ({samples})\n{ctx}");
    assert!(
        rss_max_kb < RSS_LIMIT_KB,
        "convoi's RSS reached {rss_max_kb} kB (limit {RSS_LIMIT_KB} kB)\n{ctx}"
    );
    let hwm_kb = hwm_kb.unwrap_or_else(|| panic!("no VmHWM for convoi\n{ctx}"));
    assert!(
        hwm_kb < RSS_LIMIT_KB,
        "convoi's VmHWM is {hwm_kb} kB (limit {RSS_LIMIT_KB} kB)\n{ctx}"
    );

    // The flood happened, and convoi saw it: far more scans than the 10 Hz
    // ones of the whole run, and the wrong-frame ones dropped and counted.
    let written = u64_at(fl, &["messages"]);
    let wrong = u64_at(fl, &["wrong_frame"]);
    assert!(
        written >= 10_000,
        "the flood wrote only {written} scans\n{ctx}"
    );
    assert_eq!(wrong, written / BAD_EVERY, "{ctx}");
    let scans = u64_at(during, &["convoi", "received", "scans"]);
    let dropped = u64_at(during, &["convoi", "received", "dropped"]);
    let normal = ((PRE + FLOOD + POST) * 10.0) as u64;
    assert!(
        scans > 5 * normal,
        "convoi took in {scans} scans during the flood (the 10 Hz scans of the whole run: {normal})\n{ctx}"
    );
    assert!(
        dropped >= 10 && dropped <= wrong,
        "convoi dropped {dropped} scans during the flood; {wrong} were in a wrong frame\n{ctx}"
    );
    // ... and every message it took in is accounted for: a valid scan or a
    // dropped one, never more than were written.
    assert!(scans + dropped <= written + normal, "{ctx}");

    // The robot kept driving: twists during the flood, non-zero ones among them.
    let twists = u64_at(during, &["twists", "count"]);
    let nonzero = u64_at(during, &["twists", "nonzero"]);
    assert!(twists > 0, "no twist during the flood\n{ctx}");
    assert!(nonzero > 0, "only zero twists during the flood\n{ctx}");
    assert!(r["twists_nonzero"].as_u64().unwrap_or(0) > 0, "{ctx}");

    // The wrong frame was logged once, not once per message.
    let log = convoi.log_text();
    let lines = log
        .lines()
        .filter(|l| l.contains("dropped:") && l.contains("not_laser"))
        .count();
    assert_eq!(
        lines, 1,
        "the wrong-frame scan was logged {lines} times (once expected)\n{ctx}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn twenty_megabyte_camera_frames_keep_memory_bounded_and_the_robot_driving() {
    let _one = ONE_FLOOD.lock().unwrap_or_else(|e| e.into_inner());
    let env = PeerEnv::get();
    let dir = test_dir("flood-image");
    // convoi mode (plain DWA does not decode the camera): a VLM stand-in
    // on 127.0.0.1 answering marker 1, CLIP on the tiny generated models.
    let (url, _requests) = serve_for(200, openai_body("[1]"), 200, Duration::from_secs(120));
    let config = robot_config(&dir, "raw", Some(&vlm_section(&url, KEY_VAR)));
    use_clip_test_models(&config);
    let mut convoi = start_convoi(&dir, &config, IMAGE_DOMAIN, &[(KEY_VAR, "stand-in")]);
    assert!(
        convoi.log_text().contains("mode convoi"),
        "convoi did not start in convoi mode\n{}",
        convoi.log_tail(30)
    );
    // rgb8 2600 x 2600: 20.3 MB a frame, 101 MB/s.
    let flood_args = [
        "--flood".to_string(),
        "image".into(),
        "--rate".into(),
        "5".into(),
        "--image-size".into(),
        "2600x2600".into(),
    ];
    let flood = start_flood(&env, &dir, IMAGE_DOMAIN, &flood_args);
    let w = watch(&mut convoi, flood, &dir);
    let r = &w.report;
    let fl = &r["flood"];
    let during = &r["phases"]["during"];
    eprintln!(
        "image flood: {} frames written ({} Hz); convoi during the flood: {}; twists {}; \
         RSS max {} MB over {} samples, VmHWM {:?} MB",
        fl["messages"],
        fl["achieved_hz"],
        during["convoi"],
        during["twists"],
        w.rss_max_kb / 1024,
        w.samples,
        w.hwm_kb.map(|k| k / 1024),
    );
    let ctx = format!(
        "flood {fl}\nduring {during}\nlast status {}\n{}",
        r["last_status"], w.logs
    );
    let written = u64_at(fl, &["messages"]);
    assert!(
        written as f64 >= FLOOD * 2.0,
        "the flood wrote only {written} frames\n{ctx}"
    );
    assert!(w.samples >= 3, "too few RSS samples ({})\n{ctx}", w.samples);
    assert!(
        w.rss_max_kb < IMAGE_RSS_LIMIT_KB,
        "convoi's RSS reached {} kB (limit {IMAGE_RSS_LIMIT_KB} kB)\n{ctx}",
        w.rss_max_kb
    );
    let hwm_kb = w
        .hwm_kb
        .unwrap_or_else(|| panic!("no VmHWM for convoi\n{ctx}"));
    assert!(
        hwm_kb < IMAGE_RSS_LIMIT_KB,
        "convoi's VmHWM is {hwm_kb} kB (limit {IMAGE_RSS_LIMIT_KB} kB)\n{ctx}"
    );
    // The robot kept driving.
    let twists = u64_at(during, &["twists", "count"]);
    let nonzero = u64_at(during, &["twists", "nonzero"]);
    assert!(twists > 0, "no twist during the flood\n{ctx}");
    assert!(nonzero > 0, "only zero twists during the flood\n{ctx}");
    let _ = std::fs::remove_dir_all(&dir);
}
