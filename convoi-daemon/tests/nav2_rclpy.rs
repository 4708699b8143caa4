//! Issue #23's "done when", end to end: `convoi run` drives `convoi sim
//! serve`'s robot for a Nav2 user, the rclpy peer `tests/ros/nav2_peer.py`
//! (ROS 2 Jazzy's rclpy on Fast DDS: NavigateToPose and FollowPath goals,
//! cancels, preemption, /tf, speed_limit, teleop, cmd_vel recorded). Each
//! test runs all three processes in a network namespace of its own with only
//! `lo` (Fast DDS is not pinned to loopback otherwise; needs root), on a ROS
//! domain of its own, convoi on loopback in plain DWA (no camera, no VLM):
//! the tests may run in parallel.
//!
//! The worlds are scenario files written here: an empty 12 m square room
//! (start at its centre, facing +x) and a 2 m corridor walled off 2.5 m
//! ahead. Poses the sim serve report gives are in its world frame, which is
//! odom (its odometry has no drift).
//!
//! Needs `CONVOI_ROS_PYTHON` and `CONVOI_ROS_PEER_DIR`
//! (scripts/ros-test-env.sh, sourced by scripts/test-all); fails without
//! them unless `CONVOI_SKIP_MISSING_TEST_ENV=1`.

mod common;

use common::dds::set_key;
use common::netns::Netns;
use common::process::{sigterm, wait_exit};
use common::{Reap, loopback_config, test_env_path};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// An empty room, 12 m × 12 m, the robot at its centre facing +x.
fn room() -> String {
    common::rooms::empty_room(
        "e2e_room",
        "An empty 12 m square room for the Nav2 end-to-end tests.",
        6.0,
        3.0,
    )
}

/// A 2 m wide corridor along +x, walled off across at x = 2.5.
const DEAD_END: &str = r#"
name = "e2e_dead_end"
family = "corridor"
description = "A 2 m corridor walled off 2.5 m ahead of the robot."
ceiling = 2.8
start = { x = 0.0, y = 0.0, yaw_deg = 0.0 }
goal = { x = 2.0, y = 0.0 }
reference_route = [[0.0, 0.0], [2.0, 0.0]]

[[region]]
name = "floor"
terrain = "indoor_floor"
context = "corridor"
polygon = [[-1.5, -1.0], [8.0, -1.0], [8.0, 1.0], [-1.5, 1.0]]

[[wall]]
points = [[-1.5, -1.0], [8.0, -1.0], [8.0, 1.0], [-1.5, 1.0], [-1.5, -1.0]]
height = 2.8

[[wall]]
points = [[2.5, -1.0], [2.5, 1.0]]
height = 2.8
"#;

/// What convoi logs once it plans on scans (it can drive from then on).
const READY_LINE: &str = "first scan planned on: ready";

/// A planar pose (x, y, yaw).
type Pose = (f64, f64, f64);

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let a = (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI;
    if a < -std::f64::consts::PI { a + t } else { a }
}

/// `a ∘ b`: b given in a's frame, in the frame a is given in.
fn compose(a: Pose, b: Pose) -> Pose {
    let (s, c) = a.2.sin_cos();
    (
        a.0 + c * b.0 - s * b.1,
        a.1 + s * b.0 + c * b.1,
        wrap(a.2 + b.2),
    )
}

fn inverse(a: Pose) -> Pose {
    let (s, c) = a.2.sin_cos();
    (-(c * a.0 + s * a.1), s * a.0 - c * a.1, wrap(-a.2))
}

/// What the peer printed: one event per line.
struct Peer {
    events: Vec<Value>,
    text: String,
}

impl Peer {
    fn all(&self, event: &str) -> Vec<&Value> {
        self.events.iter().filter(|e| e["event"] == event).collect()
    }

    fn first(&self, event: &str) -> &Value {
        self.events
            .iter()
            .find(|e| e["event"] == event)
            .unwrap_or_else(|| panic!("no {event} event in\n{}", self.text))
    }

    /// The result of goal `n`.
    fn result(&self, n: u64) -> &Value {
        self.events
            .iter()
            .find(|e| e["event"] == "result" && e["n"] == n)
            .unwrap_or_else(|| panic!("no result of goal {n} in\n{}", self.text))
    }

    /// The twists recorded: (peer time, linear x, angular z).
    fn twists(&self) -> Vec<(f64, f64, f64)> {
        self.all("cmd_vel")
            .iter()
            .map(|e| {
                (
                    t(e),
                    e["linear"]["x"].as_f64().expect("linear.x"),
                    e["angular"]["z"].as_f64().expect("angular.z"),
                )
            })
            .collect()
    }

    /// The events without feedback and cmd_vel, for failure messages.
    fn summary(&self) -> String {
        let kept: Vec<String> = self
            .events
            .iter()
            .filter(|e| e["event"] != "feedback" && e["event"] != "cmd_vel")
            .map(|e| e.to_string())
            .collect();
        format!(
            "{} feedback, {} cmd_vel, and:\n{}",
            self.all("feedback").len(),
            self.all("cmd_vel").len(),
            kept.join("\n")
        )
    }
}

fn t(e: &Value) -> f64 {
    e["t"].as_f64().expect("an event's t")
}

/// The pose of a geometry_msgs/Pose as JSON, planar.
fn pose_of(p: &Value) -> Pose {
    let q = &p["orientation"];
    let (z, w) = (q["z"].as_f64().unwrap(), q["w"].as_f64().unwrap());
    (
        p["position"]["x"].as_f64().unwrap(),
        p["position"]["y"].as_f64().unwrap(),
        wrap(2.0 * z.atan2(w)),
    )
}

/// What the simulator and convoi left when stopped.
struct Finished {
    report: Value,
    log: String,
}

impl Finished {
    /// The robot's true pose at the end, odom.
    fn final_pose(&self) -> Pose {
        let p = &self.report["final_pose"];
        (
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            p[2].as_f64().unwrap(),
        )
    }

    /// The robot's positions (every 0.2 s), odom.
    fn trajectory(&self) -> Vec<(f64, f64)> {
        self.report["trajectory"]
            .as_array()
            .expect("a trajectory")
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect()
    }
}

/// sim serve, convoi run and (when asked) the peer, in one namespace.
struct Stack {
    // Dropped in this order: the processes, then their namespace.
    sim: Reap,
    run: Reap,
    ns: Netns,
    dir: PathBuf,
    domain: String,
    python: PathBuf,
    peer_dir: PathBuf,
    /// The configuration convoi runs with.
    platform: convoi_core::config::PlatformConfig,
}

/// The shipped TurtleBot 2 file on loopback without a camera in `dir`,
/// `edit` applied.
fn config(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    let path = loopback_config(dir);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    std::fs::write(&path, text).unwrap();
    path
}

impl Stack {
    /// sim serve (`scenario`, `sim_args`, its config edited by `sim_edit`)
    /// and convoi run (its config edited by `run_edit`) in a namespace of
    /// their own on ROS domain `domain`, once convoi plans on scans; `None`
    /// when the ROS env is missing and may be skipped.
    fn start(
        tag: &str,
        domain: u16,
        scenario: &str,
        sim_args: &[&str],
        sim_edit: impl FnOnce(String) -> String,
        run_edit: impl FnOnce(String) -> String,
    ) -> Option<Self> {
        let python = test_env_path("CONVOI_ROS_PYTHON")?;
        let peer_dir = test_env_path("CONVOI_ROS_PEER_DIR")?;
        let dir = std::env::temp_dir().join(format!("convoi-nav2-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scenario_path = dir.join("scenario.toml");
        std::fs::write(&scenario_path, scenario).unwrap();
        let sim_config = config(&dir.join("sim"), sim_edit);
        let run_config = config(&dir.join("run"), run_edit);
        let platform =
            convoi_core::config::parse_platform(&std::fs::read_to_string(&run_config).unwrap())
                .expect("convoi's config parses");
        let ns = Netns::new(tag);
        let domain = domain.to_string();
        let file = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
        let sim = Reap(
            ns.command(env!("CARGO_BIN_EXE_convoi"))
                .args(["sim", "serve", "--duration", "120", "--scenario"])
                .arg(&scenario_path)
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
            ns.command(env!("CARGO_BIN_EXE_convoi"))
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
            ns,
            dir,
            domain,
            python,
            peer_dir,
            platform,
        };
        stack.wait_ready();
        Some(stack)
    }

    fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(name)).unwrap_or_default()
    }

    /// Until convoi logs [`READY_LINE`] (at most 40 s).
    fn wait_ready(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(40);
        while !self.read("run.log").contains(READY_LINE) {
            let gone = self.run.0.try_wait().ok().flatten().is_some()
                || self.sim.0.try_wait().ok().flatten().is_some();
            if gone || Instant::now() > deadline {
                panic!(
                    "convoi did not get ready{}\nconvoi run:\n{}\nsim serve:\n{}{}",
                    if gone {
                        " (a process ended)"
                    } else {
                        " in 40 s"
                    },
                    self.read("run.log"),
                    self.read("sim.out"),
                    self.read("sim.err")
                );
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// nav2_peer.py `args` in the namespace, killed after `limit`. Its
    /// output goes to files (a pipe read only at the end would fill and
    /// stall it).
    fn peer(&self, args: &[&str], limit: Duration) -> Peer {
        let file = |name: &str| std::fs::File::create(self.dir.join(name)).unwrap();
        let mut child = self
            .ns
            .command(&self.python)
            .arg(self.peer_dir.join("nav2_peer.py"))
            .args(["--server-timeout", "20"])
            .args(args)
            .env("ROS_DOMAIN_ID", &self.domain)
            .stdout(file("peer.out"))
            .stderr(file("peer.err"))
            .spawn()
            .expect("start nav2_peer.py");
        let status = wait_exit(&mut child, limit);
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        let stdout = self.read("peer.out");
        let text = format!(
            "nav2_peer.py {args:?}: {}\nstdout:\n{stdout}\nstderr:\n{}",
            match status {
                Some(s) => s.to_string(),
                None => format!("killed after {limit:?}"),
            },
            self.read("peer.err")
        );
        assert!(status.is_some_and(|s| s.success()), "{text}");
        let events = stdout
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}\n{text}")))
            .collect();
        Peer { events, text }
    }

    /// Stops sim serve (its report is written) and convoi (SIGTERM).
    fn finish(&mut self) -> Finished {
        sigterm(&self.sim.0);
        let sim = wait_exit(&mut self.sim.0, Duration::from_secs(15));
        sigterm(&self.run.0);
        let run = wait_exit(&mut self.run.0, Duration::from_secs(15));
        let log = self.read("run.log");
        assert!(
            sim.is_some() && run.is_some(),
            "sim serve ({sim:?}) or convoi ({run:?}) did not end on SIGTERM:\n{log}"
        );
        let report = serde_json::from_str(&self.read("sim.json")).unwrap_or_else(|e| {
            panic!(
                "sim serve's report: {e}\n{}{}",
                self.read("sim.out"),
                self.read("sim.err")
            )
        });
        Finished { report, log }
    }

    /// The test passed: its files go.
    fn done(self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }

    /// planner.goal_tolerance and goal.yaw_tolerance_deg (radians).
    fn tolerances(&self) -> (f64, f64) {
        (
            self.platform.planner.goal_tolerance,
            self.platform.goal.yaw_tolerance_deg.to_radians(),
        )
    }
}

/// The robot's true pose is within the goal's tolerances of `goal` (odom).
fn assert_at(stack: &Stack, end: &Finished, goal: Pose, context: &str) {
    let (xy_tol, yaw_tol) = stack.tolerances();
    let p = end.final_pose();
    let off = (p.0 - goal.0).hypot(p.1 - goal.1);
    let yaw_off = wrap(p.2 - goal.2).abs();
    assert!(
        off <= xy_tol && yaw_off <= yaw_tol,
        "the robot ended at {p:?}, {off:.3} m (tolerance {xy_tol}) and {yaw_off:.3} rad \
         (tolerance {yaw_tol:.3}) from the goal {goal:?} in odom\n{context}"
    );
}

fn shipped(text: String) -> String {
    text
}

/// NavigateToPose in `map` while localisation corrects (map → odom jumps
/// mid-run): feedback at 5 Hz (at least 1 Hz), SUCCEEDED, and the robot
/// stands within the goal tolerances of the goal where it is in map.
#[test]
fn navigate_to_pose_in_map_through_a_map_jump() {
    let offset: Pose = (1.0, -0.5, 0.3);
    let jump: Pose = (0.2, 0.1, 0.05);
    let Some(mut stack) = Stack::start(
        "nav-map",
        31,
        &room(),
        &[
            "--no-goal",
            "--map-offset",
            "1.0,-0.5,0.3",
            "--map-jump",
            "0.2,0.1,0.05@4",
        ],
        shipped,
        shipped,
    ) else {
        return;
    };
    let goal_in_map: Pose = (3.5, 1.0, 1.0);
    let peer = stack.peer(
        &[
            "--navigate",
            "map",
            "3.5,1.0,1.0",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    let result = peer.result(1);
    assert_eq!(result["status_name"], "SUCCEEDED", "{summary}");
    assert_eq!(result["error_code"], 0, "{summary}");
    // Feedback all the way, in map.
    let accepted = t(peer.first("goal_accepted"));
    let mut times = vec![accepted];
    for f in peer.all("feedback") {
        assert_eq!(
            f["feedback"]["current_pose"]["header"]["frame_id"], "map",
            "{f}"
        );
        times.push(t(f));
    }
    times.push(t(result));
    let drive = t(result) - accepted;
    assert!(drive > 4.0, "the jump came while driving: {drive:.1} s");
    let gap = times.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    eprintln!(
        "{} feedback in {drive:.1} s, the longest gap {gap:.3} s",
        peer.all("feedback").len()
    );
    assert!(
        gap <= 1.0 && peer.all("feedback").len() as f64 >= drive,
        "feedback: {} in {drive:.1} s, the longest gap {gap:.2} s\n{summary}",
        peer.all("feedback").len()
    );
    // Where convoi saw itself last, in map (up to a feedback period, 0.2 s,
    // before the end): by the goal.
    let (xy_tol, _) = stack.tolerances();
    let slack = 0.2 * stack.platform.robot.max_linear_velocity;
    let last = peer.all("feedback").last().copied().expect("feedback");
    let seen = pose_of(&last["feedback"]["current_pose"]["pose"]);
    assert!(
        (seen.0 - goal_in_map.0).hypot(seen.1 - goal_in_map.1) <= xy_tol + slack,
        "the last feedback's pose {seen:?} is not by the goal {goal_in_map:?} in map"
    );
    // The goal where it is in odom after the jump.
    let map_odom = compose(offset, jump);
    let goal = compose(inverse(map_odom), goal_in_map);
    assert_at(&stack, &end, goal, &summary);
    // Not where it was in odom before the jump.
    let before = compose(inverse(offset), goal_in_map);
    assert!((before.0 - goal.0).hypot(before.1 - goal.1) > 0.2);
    assert_eq!(end.report["collisions"], 0, "{}", end.report);
    assert!(
        end.log.contains("goal reached (navigate_to_pose"),
        "{}",
        end.log
    );
    stack.done();
}

/// FollowPath along an L (3 m ahead, then 2.5 m left): SUCCEEDED, at the
/// path's end, having driven by the corner (the straight line to the end
/// passes 1.9 m from it).
#[test]
fn follow_path_drives_an_l_by_its_corner() {
    let Some(mut stack) = Stack::start("follow-l", 32, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let half_pi = std::f64::consts::FRAC_PI_2;
    let mut poses: Vec<String> = (0..=12)
        .map(|i| format!("{},0,0", f64::from(i) * 0.25))
        .collect();
    poses.extend((1..=10).map(|i| format!("3,{},{half_pi}", f64::from(i) * 0.25)));
    let mut args = vec!["--follow-path", "odom"];
    args.extend(poses.iter().map(String::as_str));
    args.extend(["--exit-after-results", "--duration", "55"]);
    let peer = stack.peer(&args, Duration::from_secs(65));
    let end = stack.finish();
    let summary = peer.summary();
    let result = peer.result(1);
    assert_eq!(result["status_name"], "SUCCEEDED", "{summary}");
    assert_eq!(result["error_code"], 0, "{summary}");
    assert!(!peer.all("feedback").is_empty(), "{summary}");
    assert_at(&stack, &end, (3.0, 2.5, half_pi), &summary);
    let corner = end
        .trajectory()
        .iter()
        .map(|p| (p.0 - 3.0).hypot(p.1))
        .fold(f64::INFINITY, f64::min);
    eprintln!("passed {corner:.3} m from the corner");
    assert!(
        corner <= 0.5,
        "the robot passed {corner:.2} m from the corner (3, 0): {:?}",
        end.trajectory()
    );
    assert_eq!(end.report["collisions"], 0, "{}", end.report);
    stack.done();
}

/// A cancel while driving: a zero twist on cmd_vel within one control
/// period (0.1 s; up to 0.3 s with the scheduling of a shared machine) of
/// the cancel going out, and the goal CANCELED.
#[test]
fn a_cancel_stops_the_robot_within_a_period() {
    let Some(mut stack) = Stack::start("cancel", 33, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let peer = stack.peer(
        &[
            "--navigate",
            "odom",
            "4,0,0",
            "--cancel-after",
            "3",
            "--record-cmd-vel",
            "cmd_vel",
            "--exit-after-results",
            "--duration",
            "40",
        ],
        Duration::from_secs(50),
    );
    let end = stack.finish();
    let summary = peer.summary();
    let result = peer.result(1);
    assert_eq!(result["status_name"], "CANCELED", "{summary}");
    assert_eq!(peer.first("cancel_response")["return_code"], 0, "{summary}");
    let cancel = t(peer.first("cancel_sent"));
    let twists = peer.twists();
    assert!(
        twists.iter().any(|&(at, v, _)| at < cancel && v > 0.05),
        "the robot was not driving before the cancel: {twists:?}"
    );
    let zero = twists
        .iter()
        .find(|&&(at, v, w)| at >= cancel && v == 0.0 && w == 0.0)
        .unwrap_or_else(|| panic!("no zero twist after the cancel at {cancel}: {twists:?}"));
    eprintln!(
        "the cancel to the first zero twist: {:.3} s",
        zero.0 - cancel
    );
    assert!(
        zero.0 - cancel <= 0.3,
        "the first zero twist came {:.3} s after the cancel: {twists:?}",
        zero.0 - cancel
    );
    // Nothing but zero twists after it.
    assert!(
        twists
            .iter()
            .filter(|&&(at, _, _)| at > zero.0)
            .all(|&(_, v, w)| v == 0.0 && w == 0.0),
        "{twists:?}"
    );
    assert!(
        end.log.contains("goal canceled (navigate_to_pose"),
        "{}",
        end.log
    );
    stack.done();
}

/// A second NavigateToPose goal preempts the first: the first ends ABORTED
/// (as Nav2's simple action server ends a preempted goal), the second
/// SUCCEEDED where it was sent.
#[test]
fn a_second_goal_preempts_the_first() {
    let Some(mut stack) = Stack::start("preempt", 34, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let peer = stack.peer(
        &[
            "--navigate",
            "odom",
            "4,0,0",
            "--second-goal",
            "1.5,1.5,1.5",
            "--second-goal-after",
            "2",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    assert_eq!(peer.all("goal_accepted").len(), 2, "{summary}");
    let first = peer.result(1);
    let second = peer.result(2);
    assert_eq!(first["status_name"], "ABORTED", "{summary}");
    assert!(t(first) < t(second), "{summary}");
    assert_eq!(second["status_name"], "SUCCEEDED", "{summary}");
    assert_at(&stack, &end, (1.5, 1.5, 1.5), &summary);
    assert!(end.log.contains("goal preempted"), "{}", end.log);
    stack.done();
}

/// A corridor walled off ahead, the goal behind the wall: the robot drives
/// up to the wall, stops, and the goal is ABORTED with FollowPath's
/// FAILED_TO_MAKE_PROGRESS (105), as bt_navigator passes it on.
#[test]
fn a_blocked_corridor_aborts_with_failed_to_make_progress() {
    let Some(mut stack) = Stack::start("blocked", 35, DEAD_END, &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let peer = stack.peer(
        &[
            "--navigate",
            "odom",
            "5,0,0",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    let result = peer.result(1);
    assert_eq!(result["status_name"], "ABORTED", "{summary}");
    assert_eq!(result["error_code"], 105, "{summary}");
    let msg = result["error_msg"].as_str().unwrap();
    assert!(msg.starts_with("no progress: "), "{msg}");
    assert_eq!(end.report["collisions"], 0, "{}", end.report);
    let p = end.final_pose();
    assert!(p.0 > 1.5 && p.0 < 2.5, "stopped at the wall, not at {p:?}");
    stack.done();
}

/// A goal in a frame the transform tree does not have: ABORTED at once
/// with TF_ERROR (102), the message naming both frames.
#[test]
fn a_goal_in_an_unknown_frame_aborts_with_tf_error() {
    let Some(mut stack) = Stack::start("tf-error", 36, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let peer = stack.peer(
        &[
            "--navigate",
            "no_such_frame",
            "1,0,0",
            "--exit-after-results",
            "--duration",
            "30",
        ],
        Duration::from_secs(40),
    );
    let end = stack.finish();
    let summary = peer.summary();
    let result = peer.result(1);
    assert_eq!(result["status_name"], "ABORTED", "{summary}");
    assert_eq!(result["error_code"], 102, "{summary}");
    let msg = result["error_msg"].as_str().unwrap();
    assert!(
        msg.contains("\"no_such_frame\"") && msg.contains("\"odom\""),
        "{msg}"
    );
    let moved = end.final_pose();
    assert!(moved.0.hypot(moved.1) < 0.05, "the robot moved: {moved:?}");
    stack.done();
}

/// speed_limit at 50 % (nav2_msgs/SpeedLimit): every twist after it took
/// effect has |v| ≤ 0.5 · robot.max_linear_velocity, and the robot still
/// gets there.
#[test]
fn a_speed_limit_of_half_caps_every_twist() {
    let Some(mut stack) = Stack::start("speed", 37, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let v_max = stack.platform.robot.max_linear_velocity;
    let peer = stack.peer(
        &[
            "--speed-limit",
            "50,pct",
            "--navigate",
            "odom",
            "2.5,0,0",
            "--goal-at",
            "3",
            "--record-cmd-vel",
            "cmd_vel",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    assert_eq!(peer.result(1)["status_name"], "SUCCEEDED", "{summary}");
    // The limit took effect before the goal came.
    let cap = 0.5 * v_max;
    let limit = end
        .log
        .find(&format!("speed limit {cap:.2} m/s"))
        .unwrap_or_else(|| panic!("the limit is not logged:\n{}", end.log));
    let goal = end
        .log
        .find("new goal (navigate_to_pose)")
        .unwrap_or_else(|| panic!("no goal logged:\n{}", end.log));
    assert!(limit < goal, "{}", end.log);
    let twists = peer.twists();
    let fastest = twists.iter().map(|tw| tw.1.abs()).fold(0.0, f64::max);
    eprintln!("the fastest of {} twists: {fastest} m/s", twists.len());
    assert!(
        fastest <= cap + 1e-9 && fastest > 0.6 * cap,
        "the fastest twist {fastest} m/s, the cap {cap} m/s: {twists:?}"
    );
    stack.done();
}

/// `ros.use_sim_time = true` with sim serve's clock at half real time
/// (`/clock`, every stamp in sim time, map → odom too): the goal in map
/// is reached.
#[test]
fn use_sim_time_at_half_speed_reaches_the_goal() {
    let Some(mut stack) = Stack::start(
        "sim-time",
        38,
        &room(),
        &[
            "--no-goal",
            "--sim-time",
            "0.5",
            "--map-offset",
            "0.5,0.5,0",
        ],
        shipped,
        |t| set_key(&t, "ros", "use_sim_time", "true"),
    ) else {
        return;
    };
    let peer = stack.peer(
        &[
            "--navigate",
            "map",
            "2.5,0.5,0",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    assert_eq!(peer.result(1)["status_name"], "SUCCEEDED", "{summary}");
    assert_at(&stack, &end, (2.0, 0.0, 0.0), &summary);
    assert!(
        end.log.contains("ROS time is sim time") && end.log.contains("sim time: first /clock"),
        "{}",
        end.log
    );
    stack.done();
}

/// The scans in `base_scan`, its mount (0.1 m ahead of base_link) on
/// /tf_static, convoi told nothing (`lidar_frame = ""`, `[lidar]` at 0):
/// convoi learns the frame and the mount from TF and reaches the goal.
#[test]
fn a_scan_in_base_scan_with_its_mount_on_tf_static_is_used() {
    let Some(mut stack) = Stack::start(
        "base-scan",
        39,
        &room(),
        &["--no-goal"],
        |t| {
            set_key(
                &set_key(&t, "ros", "lidar_frame", "\"base_scan\""),
                "lidar",
                "x",
                "0.1",
            )
        },
        |t| set_key(&t, "ros", "lidar_frame", "\"\""),
    ) else {
        return;
    };
    assert_eq!(stack.platform.lidar.x, 0.0);
    let peer = stack.peer(
        &[
            "--navigate",
            "odom",
            "2.5,0.5,0",
            "--exit-after-results",
            "--duration",
            "50",
        ],
        Duration::from_secs(60),
    );
    let end = stack.finish();
    let summary = peer.summary();
    assert!(
        end.log.contains(
            "lidar frame \"base_scan\" from its scans, its mount base_link → base_scan from TF: (0.100, 0.000) m"
        ),
        "{}",
        end.log
    );
    assert!(!end.log.contains("dropped"), "{}", end.log);
    assert_eq!(peer.result(1)["status_name"], "SUCCEEDED", "{summary}");
    assert_at(&stack, &end, (2.5, 0.5, 0.0), &summary);
    stack.done();
}

/// While no goal is in force convoi publishes nothing on cmd_vel: a
/// teleop's twists are the only ones there.
#[test]
fn while_idle_teleop_twists_are_the_only_ones_on_cmd_vel() {
    let Some(mut stack) = Stack::start("teleop", 40, &room(), &["--no-goal"], shipped, shipped)
    else {
        return;
    };
    let peer = stack.peer(
        &[
            "--teleop",
            "0.1,0.2",
            "--teleop-rate",
            "10",
            "--record-cmd-vel",
            "cmd_vel",
            "--duration",
            "8",
        ],
        Duration::from_secs(20),
    );
    let end = stack.finish();
    let twists = peer.twists();
    let others: Vec<_> = twists
        .iter()
        .filter(|&&(_, v, w)| (v, w) != (0.1, 0.2))
        .collect();
    assert!(
        others.is_empty(),
        "{} twists on cmd_vel that are not the teleop's: {others:?}",
        others.len()
    );
    assert!(
        twists.len() >= 40,
        "{} teleop twists recorded",
        twists.len()
    );
    // The simulated robot drove on them.
    assert!(end.report["twists_received"].as_u64().unwrap() >= 40);
    stack.done();
}
