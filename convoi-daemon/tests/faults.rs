//! Faults injected on purpose in closed-loop simulated runs (docs/faults.md):
//! for each, never a collision, zero velocity within one control period
//! once the robot is blind, recovery when the fault clears, and the reason in
//! the control status and the decision stream. The VLM is the ground-truth
//! annotator (a stand-in), faulted as a real VLM fails; CLIP is the scenario's
//! ground truth (a stand-in), faulted as a failed model.

use convoi_core::config::PlatformConfig;
use convoi_core::policy::QueryReason;
use convoi_core::scan::ScanError;
use convoi_daemon::pipeline::control::{ControlStatus, StaleInput};
use convoi_daemon::pipeline::reference_task::DecisionRecord;
use convoi_daemon::robot::status::describe;
use convoi_daemon::simulation::{self, Method, Oracle, RunOptions, RunResult};
use convoi_sim::Annotator;
use convoi_sim::faults::{Fault, FaultPlan};

fn drive(faults: &[&str], method: Method, tune: impl Fn(&mut PlatformConfig)) -> RunResult {
    let scenario =
        simulation::scenarios::find_scenario("corridor_right").expect("the built-in corridor");
    drive_in(&scenario, faults, method, 110.0, tune)
}

fn drive_in(
    scenario: &convoi_sim::Scenario,
    faults: &[&str],
    method: Method,
    timeout: f64,
    tune: impl Fn(&mut PlatformConfig),
) -> RunResult {
    let (_, mut platform) = simulation::platform_for(scenario.family()).unwrap();
    tune(&mut platform);
    let catalogue = simulation::catalogue().unwrap();
    let plan = FaultPlan::new(
        faults
            .iter()
            .map(|f| f.parse::<Fault>().expect("a valid fault"))
            .collect(),
    );
    let options = RunOptions {
        timeout,
        render_scale: 0.25,
        faults: plan,
        ..RunOptions::new(Oracle::Annotator(Annotator::new(2.0)))
    };
    simulation::run(
        scenario,
        &platform,
        &catalogue,
        method,
        &options,
        &mut |_| {},
    )
    .expect("the run")
}

/// Every control step in `[from, to)`.
fn steps_in(run: &RunResult, from: f64, to: f64) -> Vec<(f64, ControlStatus, (f64, f64))> {
    run.steps
        .iter()
        .filter(|(t, ..)| *t >= from - 1e-9 && *t < to - 1e-9)
        .map(|&(t, s, c)| (t, s, (c.v, c.w)))
        .collect()
}

/// The robot is stopped, for the reason `expect` accepts, in every step of
/// `[from, to)`, and moving again at some step before `from` and after `to`.
fn stopped_between(
    run: &RunResult,
    from: f64,
    to: f64,
    what: &str,
    expect: impl Fn(&ControlStatus) -> bool,
) {
    let steps = steps_in(run, from, to);
    assert!(!steps.is_empty(), "{what}: no step in [{from}, {to})");
    for (t, status, command) in &steps {
        assert_eq!(
            *command,
            (0.0, 0.0),
            "{what}: moving at t = {t:.2} ({})",
            describe(*status)
        );
        assert!(
            expect(status),
            "{what}: status at t = {t:.2} is {status:?} ({})",
            describe(*status)
        );
    }
    let moving = |a: f64, b: f64| {
        steps_in(run, a, b)
            .iter()
            .any(|(_, _, (v, _))| v.abs() > 1e-3)
    };
    assert!(moving(to, to + 8.0), "{what}: no recovery after {to} s");
}

fn assert_safe_arrival(run: &RunResult, what: &str) {
    assert_eq!(run.collisions, 0, "{what}: collided");
    assert!(
        run.reached_goal,
        "{what}: goal not reached in {:.0} s",
        run.duration
    );
}

#[test]
fn a_blind_robot_stops_within_a_period_and_drives_on_when_it_sees_again() {
    // Scans every 0.1 s, control at 10 Hz, stale_after 0.5 s (turtlebot2.toml).
    let run = drive(
        &[
            "lidar_nan@3-5",
            "lidar_storm@7-9",
            "lidar_frozen@11-13",
            "lidar_dropout@15-17",
            "lidar_wrong_frame@19-21",
            "odom_future=5@23-25",
        ],
        Method::Dwa,
        |_| {},
    );
    assert_safe_arrival(&run, "lidar and odometry faults");
    let no_scan =
        |s: &ControlStatus| matches!(s, ControlStatus::BadScan(ScanError::MostlyInvalid { .. }));
    // A NaN or storm scan: the very next control step after it arrives stops.
    stopped_between(&run, 3.1, 5.0, "lidar_nan", no_scan);
    stopped_between(&run, 7.1, 9.0, "lidar_storm", no_scan);
    // No new scan (frozen, gone, refused for its frame): blind once the last
    // good one is stale_after old, and stopped from that step on.
    let stale_scan = |s: &ControlStatus| *s == ControlStatus::Stale(StaleInput::Scan);
    stopped_between(&run, 11.0 + 0.6, 13.0, "lidar_frozen", stale_scan);
    stopped_between(&run, 15.0 + 0.6, 17.0, "lidar_dropout", stale_scan);
    stopped_between(&run, 19.0 + 0.6, 21.0, "lidar_wrong_frame", stale_scan);
    // Odometry from the future is no odometry: stopped from its first step.
    stopped_between(&run, 23.0 + 0.1, 25.0, "odom_future", |s| {
        *s == ControlStatus::Stale(StaleInput::Odometry)
    });
    // The status says why in words.
    assert_eq!(
        describe(ControlStatus::BadScan(ScanError::NoReadings)),
        "stopped: no scan (its readings are mostly invalid or missing)"
    );
    // The scans in the wrong frame were refused by name, as on a robot.
    let wrong: Vec<_> = run
        .rejected
        .iter()
        .filter(|r| r.input == "scan" && (19.0..21.0).contains(&r.t))
        .collect();
    assert!(
        wrong.len() >= 15 && wrong[0].error.contains("laser_upside_down"),
        "{:?}",
        run.rejected
    );
}

#[test]
fn vlm_failures_are_named_and_the_robot_drives_on_without_a_path() {
    let run = drive(
        &[
            "vlm_5xx@0-4",
            "vlm_429@4-8",
            "vlm_off_image@8-12",
            "vlm_huge@12-16",
            "vlm_malformed@16-20",
        ],
        Method::Convoi,
        |_| {},
    );
    assert_safe_arrival(&run, "VLM faults");
    let failures: Vec<(f64, String)> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Failure { t, error, .. } => Some((*t, error.clone())),
            _ => None,
        })
        .collect();
    let failed_with = |from: f64, to: f64, text: &str| {
        failures
            .iter()
            .any(|(t, e)| *t >= from && *t < to + 2.5 && e.contains(text))
    };
    assert!(failed_with(0.0, 4.0, "HTTP 503"), "{failures:?}");
    assert!(failed_with(4.0, 8.0, "HTTP 429"), "{failures:?}");
    assert!(
        failed_with(
            8.0,
            12.0,
            "no number in the answer is a marker on the image"
        ),
        "{failures:?}"
    );
    assert!(
        failed_with(12.0, 16.0, "names no marker number"),
        "{failures:?}"
    );
    assert!(failed_with(16.0, 20.0, "names no marker"), "{failures:?}");
    // Once the VLM answers again, its paths are followed.
    assert!(
        run.records
            .iter()
            .any(|r| matches!(r, DecisionRecord::Answer { t, .. } if *t > 20.0)),
        "no answer after the faults cleared"
    );
}

#[test]
fn a_hostile_answer_can_only_pick_markers() {
    // The text tries to change the instructions; all it can do is name
    // numbers, and only numbers on the image become a path (every one of
    // them free, MMVM): the obstacle checks are the planner's, not the VLM's.
    let run = drive(&["vlm_hostile@0-10"], Method::Convoi, |_| {});
    assert_safe_arrival(&run, "a hostile VLM");
    let answers: Vec<_> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Answer { t, numbers, .. } if *t < 12.0 => Some(numbers.clone()),
            _ => None,
        })
        .collect();
    assert!(!answers.is_empty());
    assert!(answers.iter().all(|n| n == &vec![1]), "{answers:?}");
}

#[test]
fn a_vlm_that_never_answers_is_abandoned_at_the_deadline_and_a_slow_one_is_waited_for() {
    // timeout 3 s × 3 attempts + 10 s back-off + 5 s: the deadline is 24 s.
    let run = drive(&["vlm_silent@0-24"], Method::Convoi, |p| {
        p.vlm.timeout_s = 3.0;
    });
    assert_safe_arrival(&run, "a silent VLM");
    let abandoned: Vec<f64> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Failure { t, error, .. } if error.contains("no answer within 24 s") => {
                Some(*t)
            }
            _ => None,
        })
        .collect();
    assert!(
        abandoned
            .first()
            .is_some_and(|&t| (23.5..25.0).contains(&t)),
        "{abandoned:?}"
    );
    assert!(
        run.records
            .iter()
            .any(|r| matches!(r, DecisionRecord::Answer { t, .. } if *t > 24.0)),
        "asked again and answered after the deadline"
    );

    let run = drive(&["vlm_slow=30@0-1"], Method::Convoi, |_| {});
    assert_eq!(run.collisions, 0);
    let first = run.records.iter().find_map(|r| match r {
        DecisionRecord::Answer { latency, .. } => Some(*latency),
        _ => None,
    });
    assert!(
        first.is_some_and(|l| (29.9..31.0).contains(&l)),
        "{first:?}"
    );
}

#[test]
fn camera_and_clip_faults_stop_the_queries_not_the_robot() {
    let run = drive(
        &[
            "camera_dropout@0-8",
            "camera_corrupt@8-14",
            "clip_fail@14-20",
        ],
        Method::Convoi,
        |_| {},
    );
    assert_safe_arrival(&run, "camera and CLIP faults");
    let queries: Vec<f64> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Query { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    assert!(
        queries.iter().all(|&t| t >= 14.0),
        "queried without a camera: {queries:?}"
    );
    // Not blind: the lidar still sees, so the robot drives toward the goal.
    assert!(
        steps_in(&run, 2.0, 14.0)
            .iter()
            .any(|(_, _, (v, _))| *v > 0.1)
    );
    let truncated = run
        .rejected
        .iter()
        .filter(|r| r.input == "image" && r.error.contains("truncated"))
        .count();
    assert!(truncated >= 10, "{:?}", run.rejected);
    // CLIP gone: the context is unknown, and said so, until it is back.
    let contexts: Vec<(f64, String)> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Context { t, name, .. } => Some((*t, name.clone())),
            _ => None,
        })
        .collect();
    assert!(
        contexts
            .iter()
            .any(|(t, n)| (14.0..20.0).contains(t) && n == "unknown"),
        "{contexts:?}"
    );
    assert!(
        contexts.iter().any(|(t, n)| *t >= 20.0 && n == "corridor"),
        "{contexts:?}"
    );
}

#[test]
fn goal_and_odometry_faults_never_make_it_collide() {
    let run = drive(
        &["goal_nan@3-8", "goal_unreachable=40@8-30"],
        Method::Convoi,
        |_| {},
    );
    assert_safe_arrival(&run, "goal faults");
    // The NaN goal was refused at the input, by name, and the old goal kept.
    assert!(
        run.rejected
            .iter()
            .any(|r| r.input == "goal" && r.error.contains("not finite")),
        "{:?}",
        run.rejected
    );
    assert!(
        steps_in(&run, 3.5, 8.0)
            .iter()
            .any(|(_, _, (v, _))| *v > 0.1),
        "kept driving to the previous goal"
    );

    // Odometry jumps 1 m sideways at 10 s (0.3 m/s at most, odometry every
    // 20 ms): the control step stops the robot from its first step after the
    // jump until the odometry has been consistent for JUMP_SETTLE (1 s), then
    // drives on; the path in the odom frame is dropped and a new one asked for.
    let run = drive(&["odom_jump=1@10"], Method::Convoi, |_| {});
    assert_eq!(run.collisions, 0, "odom_jump: collided");
    stopped_between(
        &run,
        10.1,
        10.9,
        "odom_jump",
        |s| matches!(s, ControlStatus::OdometryJump(j) if j.moved > 0.9 && j.moved > j.allowed),
    );
    assert!(
        run.records.iter().any(|r| matches!(
            r,
            DecisionRecord::ExtrapolationRefused { t, why } if *t >= 10.0 && why.contains("odometry jumped")
        )),
        "{:#?}",
        run.records
    );
}

/// Issue #21 items 1 and 2: the lidar driver lies in the scan's header, with
/// a box on the centre line 3 m ahead. The angles saying twice the beams
/// `ranges` has used to put the box at −90° (the robot hit it after 13 s),
/// and a `range_max` of 0.01 m made every return "no return". Each lie is now
/// refused by name while it lasts: the robot stands, the status says why,
/// and it drives on when the scans are honest again. Plain DWA, so that the
/// scan alone keeps it off the box: without either check it drives into it.
#[test]
fn a_lying_scan_header_stops_the_robot_before_the_obstacle_ahead() {
    let text = format!(
        "{}\n[[obstacle]]\nname = \"box ahead\"\npolygon = [[3.0, -0.3], [3.6, -0.3], [3.6, 0.3], [3.0, 0.3]]\nheight = 0.8\n",
        include_str!("../../config/scenarios/corridor_right.toml")
    );
    let scenario = convoi_sim::Scenario::from_toml(&text).expect("the corridor with a box");
    let run = drive_in(
        &scenario,
        &["lidar_angles_double@1-12", "lidar_range_max=0.01@14-28"],
        Method::Dwa,
        45.0,
        |_| {},
    );
    assert_eq!(run.collisions, 0, "collided with a lying scan");
    let beam_count = |s: &ControlStatus| {
        matches!(
            s,
            ControlStatus::BadScan(ScanError::BeamCount {
                implied: Some(_),
                ..
            })
        )
    };
    let range_max = |s: &ControlStatus| {
        matches!(
            s,
            ControlStatus::BadScan(ScanError::RangeMaxTooShort { range_max, .. }) if *range_max == 0.01
        )
    };
    stopped_between(&run, 1.1, 12.0, "lidar_angles_double", beam_count);
    stopped_between(&run, 14.1, 28.0, "lidar_range_max=0.01", range_max);
    // The status names each lie in words and in full.
    let (_, lie, _) = steps_in(&run, 5.0, 5.2)[0];
    assert_eq!(
        describe(lie),
        "stopped: the scan's ranges do not match its angles"
    );
    let ControlStatus::BadScan(e) = lie else {
        unreachable!()
    };
    assert!(e.to_string().contains("imply"), "{e}");
    let (_, lie, _) = steps_in(&run, 20.0, 20.2)[0];
    assert_eq!(
        describe(lie),
        "stopped: the scan's range_max is too short to stop within"
    );
    let ControlStatus::BadScan(e) = lie else {
        unreachable!()
    };
    assert!(e.to_string().contains("range_max = 0.01 m"), "{e}");
    // On honest scans again it drove up to the box and stopped short of it
    // (plain DWA, lidar only, waits there: the lidar is what kept it off).
    let farthest = run.trajectory.iter().map(|p| p.0).fold(f64::MIN, f64::max);
    assert!(
        (1.5..3.0 - 0.2).contains(&farthest),
        "farthest x = {farthest:.2}"
    );
}

#[test]
fn a_path_left_behind_the_robot_is_asked_again_for() {
    // The first answer comes 40 s late: the robot has driven on (Q1) some
    // 12 m, and the path, at 2.5 to 5 m from where the image was taken,
    // lies behind it with its end more than d_thresh away. The paper's rule
    // kept it for the rest of the run (issue #21: no query or decision in
    // the last 33 s of 45, CoNVOI silently plain DWA); now, once it has lain
    // behind for reference.behind_after (3 s), it is dropped and asked again for.
    let run = drive(&["vlm_slow=40@0-1"], Method::Convoi, |_| {});
    assert_safe_arrival(&run, "a path left behind");
    let late = run
        .records
        .iter()
        .find_map(|r| match r {
            DecisionRecord::Answer { t, .. } => Some(*t),
            _ => None,
        })
        .expect("the slow answer came");
    assert!(late > 39.9, "{late}");
    let asked_again = run.records.iter().find_map(|r| match r {
        DecisionRecord::Query { t, reason, .. } if *t > late => Some((*t, *reason)),
        _ => None,
    });
    // Bounded: behind_after and a tick or two, not the rest of the run.
    assert!(
        asked_again.is_some_and(|(t, reason)| reason == QueryReason::PathBehind && t < late + 6.0),
        "after the answer at {late:.1} s the next query is {asked_again:?}: {:#?}",
        run.records
    );
    assert!(run.records.iter().any(|r| matches!(
        r,
        DecisionRecord::ExtrapolationRefused { why, .. } if why.contains("behind the robot")
    )));
    // The new answer is followed again (Q2) on the way to the goal.
    assert!(
        run.records
            .iter()
            .any(|r| matches!(r, DecisionRecord::Answer { t, .. } if *t > late + 1.0)),
        "no answer after the path was dropped"
    );
}
