//! `convoi sim serve` as ROS 2 tools read it (issue #23), read by
//! `tests/dds/sim_listener.py` on Eclipse Cyclone DDS with their QoS: `/tf`
//! by a reliable reader (tf2's, RViz's), map → odom at `--map-offset` and
//! jumped at `--map-jump`'s time, `/clock` advancing at `--sim-time`'s factor
//! of the wall clock, the goal (in map) taken by a late-joining
//! transient-local reader exactly once; and with `--no-goal` and no
//! `--sim-time`, no goal and no `/clock`. DDS on loopback, in a namespace of
//! its own (so that no other test's `convoi run` reads its topics) and on a
//! domain of each test's own (`/tf` and `/clock` are in no namespace): 230
//! and 231, which no other test file uses.

mod common;

use common::dds::{PeerEnv, Reaped, set_config_key, test_dir};
use common::loopback_config;
use serde_json::Value;
use std::fs::File;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const NAMESPACE: &str = "/convoi_sim_graph_test";

/// The domain of test `index` (0 or 1) of this file.
fn domain(index: u16) -> u16 {
    assert!(index < 2);
    230 + index
}

fn spawn(name: &str, mut cmd: Command, log: &Path) -> Reaped {
    let file = File::create(log).expect("log file");
    cmd.stdin(Stdio::null())
        .stdout(file.try_clone().expect("log file"))
        .stderr(file);
    Reaped {
        name: name.into(),
        child: cmd.spawn().unwrap_or_else(|e| panic!("start {name}: {e}")),
        log: log.to_path_buf(),
    }
}

/// `convoi sim serve ARGS` on loopback in [`NAMESPACE`], started and
/// publishing (its "driving from" line said; 60 s at most).
fn sim_serve(dir: &Path, domain: u16, args: &[&str]) -> Reaped {
    let config = loopback_config(dir);
    set_config_key(&config, "ros", "namespace", &format!("{NAMESPACE:?}"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_convoi"));
    cmd.args(["sim", "serve", "--config"])
        .arg(&config)
        .arg("--report")
        .arg(dir.join("sim.json"))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RUST_LOG", "info,rustdds=warn")
        .env("NO_COLOR", "1");
    let mut sim = spawn("convoi sim serve", cmd, &dir.join("sim.log"));
    let deadline = Instant::now() + Duration::from_secs(60);
    while !sim.log_text().contains("driving from") {
        assert!(
            Instant::now() < deadline && sim.running(),
            "sim serve did not start\n{}",
            sim.log_tail(30)
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    sim
}

/// sim_listener.py for `duration` wall seconds, its goal reader made
/// `goal_after` seconds in; returns its report once it ended.
fn listen(dir: &Path, domain: u16, duration: f64, goal_after: f64, sim: &Reaped) -> Value {
    let env = PeerEnv::get();
    let mut cmd = Command::new(&env.python);
    cmd.arg(env.dir.join("sim_listener.py"))
        .args(["--domain", &domain.to_string()])
        .args(["--duration", &duration.to_string()])
        .args(["--goal-after", &goal_after.to_string()])
        .args(["--goal-topic", &format!("{NAMESPACE}/goal_pose")])
        .arg("--report")
        .arg(dir.join("listener.json"))
        .env("CYCLONEDDS_URI", env.cyclone_uri());
    let mut listener = spawn("sim_listener.py", cmd, &dir.join("listener.log"));
    let status = listener.wait_for(Duration::from_secs_f64(duration + 30.0));
    let logs = format!("{}{}", listener.log_tail(20), sim.log_tail(30));
    assert!(
        status.is_some_and(|s| s.success()),
        "the listener failed: {status:?}\n{logs}"
    );
    let text = std::fs::read_to_string(dir.join("listener.json"))
        .unwrap_or_else(|e| panic!("no listener report ({e})\n{logs}"));
    serde_json::from_str(&text).expect("listener JSON")
}

fn rows(report: &Value, key: &str) -> Vec<Vec<Value>> {
    report[key]
        .as_array()
        .unwrap_or_else(|| panic!("no {key} in the report"))
        .iter()
        .map(|r| r.as_array().expect("a row").clone())
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

#[test]
fn ros_tools_read_tf_map_to_odom_and_its_jump_the_clock_and_one_latched_goal() {
    let dir = test_dir("sim-graph");
    // 8 s of sim time at half speed: 16 s of wall clock; the jump at 3 s.
    let mut sim = sim_serve(
        &dir,
        domain(0),
        &[
            "--duration",
            "8",
            "--sim-time",
            "0.5",
            "--map-offset",
            "1,2,0.5",
            "--map-jump",
            "0.5,-0.25,0.1@3",
            "--goal-frame",
            "map",
        ],
    );
    let r = listen(&dir, domain(0), 13.0, 4.0, &sim);
    let status = sim.wait_for(Duration::from_secs(30));
    let context = format!("listener report: {r}\n{}", sim.log_tail(30));
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{context}");
    let sim_report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sim.json")).expect("--report"))
            .expect("report JSON");
    assert!(
        near(f(&sim_report["duration_s"]), 8.0),
        "{sim_report}\n{context}"
    );

    // /tf reaches a reliable reader: odom → base_link every step.
    let odom_to_base = r["odom_to_base"].as_u64().unwrap_or(0);
    assert!(odom_to_base > 50, "{odom_to_base} odom → base\n{context}");
    // /tf_static: the mounts, latched.
    let statics = rows(&r, "tf_static_children");
    for child in ["laser", "camera"] {
        assert!(
            statics.iter().any(|p| p[0] == "base_link" && p[1] == child),
            "no base_link → {child} on /tf_static\n{context}"
        );
    }

    // map → odom: the offset before 3 s of sim time, offset + jump from then.
    let map = rows(&r, "map_to_odom");
    let (before, after): (Vec<_>, Vec<_>) = map.iter().partition(|m| f(&m[0]) < 3.0 - 1e-9);
    assert!(
        before.len() > 10 && after.len() > 10,
        "{} map → odom before the jump, {} after\n{context}",
        before.len(),
        after.len()
    );
    for m in &before {
        assert!(
            near(f(&m[1]), 1.0) && near(f(&m[2]), 2.0) && near(f(&m[3]), 0.5),
            "before the jump: {m:?}"
        );
    }
    for m in &after {
        assert!(
            near(f(&m[1]), 1.5) && near(f(&m[2]), 1.75) && near(f(&m[3]), 0.6),
            "after the jump: {m:?}"
        );
    }
    // Stamped with the sim clock (from 0, never past the 8 s served).
    assert!(
        map.iter().all(|m| (0.0..=8.0).contains(&f(&m[0]))),
        "{context}"
    );

    // /clock: both a best-effort (rclcpp's ClockQoS) and a reliable reader
    // get it, in order, at about half the wall clock's pace.
    for key in ["clock_best_effort", "clock_reliable"] {
        let clock = rows(&r, key);
        assert!(
            clock.len() > 50,
            "{} samples on {key}\n{context}",
            clock.len()
        );
        let sim_t: Vec<f64> = clock.iter().map(|c| f(&c[0])).collect();
        assert!(
            sim_t.windows(2).all(|w| w[1] >= w[0]) && sim_t[0] >= 0.0,
            "{key} goes back: {sim_t:?}"
        );
        let (first, last) = (&clock[0], &clock[clock.len() - 1]);
        let wall = f(&last[1]) - f(&first[1]);
        let rate = (f(&last[0]) - f(&first[0])) / wall;
        assert!(wall > 5.0, "{key} over {wall} s only\n{context}");
        assert!(
            (0.3..=0.7).contains(&rate),
            "{key}: sim time ran at {rate:.3} × the wall clock, not about 0.5\n{context}"
        );
    }

    // The goal: sent once, when the listener's volatile reader (as convoi
    // run's) had matched; the transient-local reader made 4 s in gets that
    // one goal from the writer's history, once. In map: the scenario's goal
    // through map → odom at the start.
    let early = rows(&r, "goals_volatile");
    assert_eq!(early.len(), 1, "volatile goal reader: {early:?}\n{context}");
    let made = f(&r["goal_reader_made_s"]);
    assert!(
        f(&early[0][4]) < made,
        "the goal was sent after the late reader was made\n{context}"
    );
    let goals = rows(&r, "goals");
    assert_eq!(goals.len(), 1, "goals read: {goals:?}\n{context}");
    assert_eq!(goals[0][..4], early[0][..4], "the same goal");
    let g = &goals[0];
    let (gx, gy) = (f(&sim_report["goal"][0]), f(&sim_report["goal"][1]));
    let (s, c) = 0.5f64.sin_cos();
    let (x, y) = (1.0 + c * gx - s * gy, 2.0 + s * gx + c * gy);
    assert_eq!(g[0], "map", "{g:?}");
    assert!(
        near(f(&g[1]), x) && near(f(&g[2]), y) && near(f(&g[3]), 0.5),
        "goal {g:?}, not ({x}, {y}, 0.5)"
    );
    assert!(
        sim.log_text().contains("goal sent at"),
        "the goal is not logged\n{context}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_goal_no_clock_and_no_map_without_their_flags() {
    let dir = test_dir("sim-graph-no-goal");
    let mut sim = sim_serve(&dir, domain(1), &["--duration", "60", "--no-goal"]);
    let r = listen(&dir, domain(1), 6.0, 1.0, &sim);
    let _ = sim.terminate(Duration::from_secs(15));
    let context = format!("listener report: {r}\n{}", sim.log_tail(30));
    assert!(
        r["odom_to_base"].as_u64().unwrap_or(0) > 50,
        "no /tf\n{context}"
    );
    assert_eq!(rows(&r, "goals").len(), 0, "{context}");
    assert_eq!(rows(&r, "goals_volatile").len(), 0, "{context}");
    assert_eq!(rows(&r, "clock_best_effort").len(), 0, "{context}");
    assert_eq!(rows(&r, "clock_reliable").len(), 0, "{context}");
    assert_eq!(rows(&r, "map_to_odom").len(), 0, "{context}");
    assert!(sim.log_text().contains("no goal (--no-goal)"), "{context}");
    let _ = std::fs::remove_dir_all(&dir);
}
