use super::*;
use crate::pipeline::control::ControlOutput;
use crate::pipeline::slots::Odometry;
use convoi_core::config::parse_platform;
use convoi_core::planner::{Command, NoAdmissiblePolicy};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

fn s(secs: f64) -> Stamp {
    Stamp::from_secs_f64(secs)
}

fn iso(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn setup() -> (GoalManager, TfBuffer, InputSlots) {
    let platform = parse_platform("").expect("defaults are valid");
    let mut tf = TfBuffer::default();
    tf.set_transform("map", "odom", s(0.0), iso(10.0, 5.0, 0.0), false)
        .unwrap();
    let slots = InputSlots::default();
    slots.put_odom(
        s(0.0),
        Odometry {
            pose: Pose2::default(),
            v: 0.0,
            w: 0.0,
        },
    );
    (GoalManager::new(&platform), tf, slots)
}

fn in_map(x: f64, y: f64, yaw: f64) -> GoalRequest {
    GoalRequest {
        origin: GoalOrigin::NavigateToPose,
        frame: "map".into(),
        pose: Pose2::new(x, y, yaw),
        honour_yaw: true,
        route: Vec::new(),
    }
}

fn step(at: Stamp, goal: u64, status: ControlStatus) -> StepOutput {
    StepOutput {
        seq: 1,
        stamp: at,
        output: ControlOutput {
            command: Command::default(),
            status,
            goal: Some(goal),
        },
        took_ns: 0,
        scan_received: None,
    }
}

fn slot_goal(slots: &InputSlots) -> Goal {
    slots
        .goal
        .load()
        .as_deref()
        .expect("a goal is in force")
        .value
}

#[test]
fn a_goal_in_map_is_brought_into_odom_every_period_and_stays_put_in_map() {
    let (mut m, mut tf, slots) = setup();
    let started = m
        .start(in_map(13.0, 5.0, 0.5), s(0.1), &tf, &slots)
        .unwrap();
    assert_eq!(started.preempted, None);
    let ticket = started.ticket;
    let g = slot_goal(&slots);
    assert_eq!(g.id, ticket);
    assert!(
        (g.position.0 - 3.0).abs() < 1e-9 && g.position.1.abs() < 1e-9,
        "{g:?}"
    );
    assert!((g.yaw.unwrap() - 0.5).abs() < 1e-9);
    // Localisation corrects map → odom by 1 m: the goal keeps its number and
    // its place in map, so it moves 1 m in odom at the next period.
    tf.set_transform("map", "odom", s(0.5), iso(11.0, 5.0, 0.0), false)
        .unwrap();
    assert_eq!(m.period(s(0.6), &tf, &slots, None), None);
    let g = slot_goal(&slots);
    assert_eq!(g.id, ticket);
    assert!((g.position.0 - 2.0).abs() < 1e-9, "{g:?}");
    // Feedback in the goal's frame: the robot at odom (0, 0) is at map (11, 5).
    let p = m.progress(s(0.6), &tf, &slots).unwrap();
    assert!(
        (p.pose.x - 11.0).abs() < 1e-9 && (p.pose.y - 5.0).abs() < 1e-9,
        "{p:?}"
    );
    assert!((p.distance_remaining - 2.0).abs() < 1e-9);
    // Reached when the control step says so for this goal (not another).
    assert_eq!(
        m.period(
            s(0.7),
            &tf,
            &slots,
            Some(&step(
                s(0.7),
                ticket + 7,
                ControlStatus::Planned(PlanOutcome::GoalReached)
            ))
        ),
        None
    );
    let ended = m
        .period(
            s(0.8),
            &tf,
            &slots,
            Some(&step(
                s(0.8),
                ticket,
                ControlStatus::Planned(PlanOutcome::GoalReached),
            )),
        )
        .expect("reached");
    assert_eq!(ended.outcome, Outcome::Reached);
    assert!(
        slots.goal.load().is_none(),
        "the robot is left without a goal"
    );
    assert_eq!(m.period(s(0.9), &tf, &slots, None), None, "ended once");
}

#[test]
fn a_frame_that_cannot_be_reached_refuses_or_aborts_naming_both_frames() {
    let (mut m, tf, slots) = setup();
    let mut request = in_map(1.0, 0.0, 0.0);
    request.frame = "earth".into();
    let e = m.start(request, s(0.1), &tf, &slots).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("\"earth\"") && text.contains("\"odom\""),
        "{text}"
    );
    assert!(slots.goal.load().is_none());
    // In force, then localisation stops: after the tolerance (1 s) it aborts.
    m.start(in_map(13.0, 5.0, 0.0), s(0.5), &tf, &slots)
        .unwrap();
    assert_eq!(m.period(s(0.9), &tf, &slots, None), None);
    let ended = m
        .period(s(1.2), &tf, &slots, None)
        .expect("stale map → odom");
    let Outcome::Failed(GoalFailure::Transform(TfError::Stale { .. })) = &ended.outcome else {
        panic!("{ended:?}");
    };
    assert!(slots.goal.load().is_none());
}

#[test]
fn a_new_goal_preempts_and_a_cancel_stops() {
    let (mut m, tf, slots) = setup();
    let first = m
        .start(in_map(13.0, 5.0, 0.0), s(0.1), &tf, &slots)
        .unwrap()
        .ticket;
    let started = m
        .start(in_map(14.0, 5.0, 0.0), s(0.2), &tf, &slots)
        .unwrap();
    let (second, preempted) = (started.ticket, started.preempted);
    assert_ne!(first, second);
    let preempted = preempted.expect("the first goal ended");
    assert_eq!(
        (preempted.ticket, preempted.outcome),
        (first, Outcome::Preempted)
    );
    assert_eq!(m.cancel(Some(first), s(0.3), &slots), None, "not in force");
    let ended = m.cancel(Some(second), s(0.3), &slots).unwrap();
    assert_eq!(ended.outcome, Outcome::Canceled);
    assert!(slots.goal.load().is_none());
}

#[test]
fn no_admissible_motion_or_no_progress_fails_the_goal() {
    let (mut m, mut tf, slots) = setup();
    let t = m
        .start(in_map(13.0, 5.0, 0.0), s(0.0), &tf, &slots)
        .unwrap()
        .ticket;
    let blocked = ControlStatus::Planned(PlanOutcome::NoAdmissible {
        command: Command::default(),
        policy: NoAdmissiblePolicy::Stop,
    });
    let mut ended = None;
    for k in 0..80 {
        let now = s(0.1 * k as f64);
        tf.set_transform("map", "odom", now, iso(10.0, 5.0, 0.0), false)
            .unwrap();
        if let Some(e) = m.period(now, &tf, &slots, Some(&step(now, t, blocked))) {
            ended = Some((k, e));
            break;
        }
    }
    let (k, e) = ended.expect("no valid control ends the goal");
    assert!(
        matches!(
            e.outcome,
            Outcome::Failed(GoalFailure::NoValidControl { .. })
        ),
        "{e:?}"
    );
    assert_eq!(k, 50, "after goal.no_valid_control_s = 5 s");
    // Driving but standing still (a blocked corridor): no progress after 10 s.
    tf.set_transform("map", "odom", s(10.0), iso(10.0, 5.0, 0.0), false)
        .unwrap();
    let t = m
        .start(in_map(13.0, 5.0, 0.0), s(10.0), &tf, &slots)
        .unwrap()
        .ticket;
    let driving = ControlStatus::Planned(PlanOutcome::Drive {
        command: Command { v: 0.1, w: 0.0 },
        used_reference: false,
        cost: Default::default(),
    });
    let mut ended = None;
    for k in 0..150 {
        let now = s(10.0 + 0.1 * k as f64);
        tf.set_transform("map", "odom", now, iso(10.0, 5.0, 0.0), false)
            .unwrap();
        if let Some(e) = m.period(now, &tf, &slots, Some(&step(now, t, driving))) {
            ended = Some((k, e));
            break;
        }
    }
    let (k, e) = ended.expect("no progress ends the goal");
    assert!(
        matches!(e.outcome, Outcome::Failed(GoalFailure::NoProgress { .. })),
        "{e:?}"
    );
    assert!(
        (100..=102).contains(&k),
        "after goal.progress_time_s = 10 s: {k}"
    );
    let Outcome::Failed(f) = &e.outcome else {
        unreachable!()
    };
    assert!(f.to_string().contains("0.5 m"), "{f}");
}

#[test]
fn a_route_is_the_reference_path_in_odom_and_can_be_replaced_without_a_stop() {
    let (mut m, tf, slots) = setup();
    let request = GoalRequest {
        origin: GoalOrigin::FollowPath,
        frame: "map".into(),
        pose: Pose2::new(12.0, 7.0, 0.0),
        honour_yaw: false,
        route: vec![(10.0, 5.0), (12.0, 5.0), (12.0, 7.0)],
    };
    let t = m.start(request, s(0.1), &tf, &slots).unwrap().ticket;
    let path = slots.route.load_full().expect("the route is the reference");
    assert_eq!(path.points, vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]);
    assert_eq!(slot_goal(&slots).yaw, None);
    let p = m.progress(s(0.1), &tf, &slots).unwrap();
    assert!((p.distance_remaining - 4.0).abs() < 1e-9, "{p:?}");
    // A new path on the same goal: same number, new reference, goal kept.
    let new_route = GoalRequest {
        origin: GoalOrigin::FollowPath,
        frame: "map".into(),
        pose: Pose2::new(12.0, 3.0, 0.0),
        honour_yaw: false,
        route: vec![(10.0, 5.0), (12.0, 5.0), (12.0, 3.0)],
    };
    let replaced = m.replace_route(t, new_route, s(0.2), &tf, &slots).unwrap();
    assert!(replaced);
    assert_eq!(slot_goal(&slots).id, t);
    assert_eq!(slots.route.load_full().unwrap().points[2], (2.0, -2.0));
    m.cancel(None, s(0.3), &slots).unwrap();
    assert!(slots.route.load().is_none(), "the route goes with it");
}

#[test]
fn a_goal_in_a_frame_that_moves_with_the_robot_is_taken_in_odom_when_it_comes() {
    let (mut m, mut tf, slots) = setup();
    tf.set_transform(
        "odom",
        "base_link",
        s(0.0),
        iso(1.0, 0.0, std::f64::consts::FRAC_PI_2),
        false,
    )
    .unwrap();
    let mut request = in_map(2.0, 0.0, 0.0);
    request.frame = "base_link".into();
    m.start(request, s(0.1), &tf, &slots).unwrap();
    // 2 m ahead of a robot at (1, 0) facing +y: (1, 2) in odom, for good.
    let g = slot_goal(&slots);
    assert!(
        (g.position.0 - 1.0).abs() < 1e-9 && (g.position.1 - 2.0).abs() < 1e-9,
        "{g:?}"
    );
    tf.set_transform(
        "odom",
        "base_link",
        s(0.5),
        iso(1.0, 1.0, std::f64::consts::FRAC_PI_2),
        false,
    )
    .unwrap();
    m.period(s(0.6), &tf, &slots, None);
    let g = slot_goal(&slots);
    assert!(
        (g.position.1 - 2.0).abs() < 1e-9,
        "the robot moved, the goal did not: {g:?}"
    );
}

#[test]
fn the_same_topic_goal_again_is_the_goal_in_force() {
    let (mut m, tf, slots) = setup();
    let mut request = in_map(13.0, 5.0, 0.0);
    request.origin = GoalOrigin::Topic;
    let first = m.start(request.clone(), s(0.1), &tf, &slots).unwrap();
    let again = m.start(request.clone(), s(0.5), &tf, &slots).unwrap();
    assert!(!first.repeated && again.repeated);
    assert_eq!((again.ticket, again.preempted), (first.ticket, None));
    // An action goal with the same pose is a new goal (bt_navigator preempts).
    request.origin = GoalOrigin::NavigateToPose;
    let action = m.start(request, s(0.6), &tf, &slots).unwrap();
    assert!(!action.repeated && action.preempted.is_some());
    // A goal in odom needs no transform at all.
    let mut odom = in_map(1.0, 0.0, 0.0);
    odom.frame = "odom".into();
    let (mut m2, empty, slots2) = (
        GoalManager::new(&parse_platform("").unwrap()),
        TfBuffer::default(),
        InputSlots::default(),
    );
    assert!(m2.start(odom, s(0.0), &empty, &slots2).is_ok());
}

#[test]
fn a_long_route_is_given_to_the_control_step_as_a_bounded_window_ahead() {
    // A Nav2 path: a point every 5 cm for 40 m.
    let route: Vec<(f64, f64)> = (0..=800).map(|i| (i as f64 * 0.05, 0.0)).collect();
    let w = route_window(&route, (10.02, 0.3));
    assert_eq!(w.len(), ROUTE_POINTS);
    assert_eq!(w[0], (10.0, 0.0), "from the nearest point");
    assert!(w.windows(2).all(|p| (p[1].0 - p[0].0) >= 0.25 - 1e-9));
    // Near its end the end itself is kept.
    let w = route_window(&route, (39.0, 0.0));
    assert_eq!(w.last(), Some(&(40.0, 0.0)));
    assert!(route_window(&[], (0.0, 0.0)).is_empty());
}

#[test]
fn a_vlm_path_near_the_route_is_followed_and_queries_steer_by_the_route_ahead() {
    let route = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)];
    assert!(within_corridor(&[(2.0, 0.8), (9.5, 3.0)], &route, 1.0));
    assert!(
        !within_corridor(&[(2.0, 0.8), (5.0, 4.0)], &route, 1.0),
        "cuts the corner"
    );
    assert!(!within_corridor(&[(1.0, 0.0)], &[], 1.0));
    let slots = InputSlots::default();
    slots.put_goal(s(0.0), (10.0, 10.0));
    assert_eq!(
        query_goal(&slots, (0.0, 0.0), 4.0),
        Some((10.0, 10.0)),
        "no route: the goal"
    );
    slots.put_route(Some(ReferencePath {
        points: route_window(&route, (0.0, 0.0)),
        capture_pose: Pose2::default(),
        context: "follow_path".into(),
        extrapolated: 0,
    }));
    // The first route point more than d_thresh = 4 m away: the corner.
    assert_eq!(query_goal(&slots, (0.0, 0.0), 4.0), Some((10.0, 0.0)));
    // Past the corner, the route's end.
    assert_eq!(query_goal(&slots, (10.0, 7.0), 4.0), Some((10.0, 10.0)));
}

#[test]
fn a_goal_without_any_odometry_fails_as_no_progress() {
    let platform = parse_platform("").unwrap();
    let (mut m, slots) = (GoalManager::new(&platform), InputSlots::default());
    let mut request = in_map(1.0, 0.0, 0.0);
    request.frame = "odom".into();
    let t = m
        .start(request, s(0.0), &TfBuffer::default(), &slots)
        .unwrap()
        .ticket;
    let driving = ControlStatus::Stale(crate::pipeline::control::StaleInput::Odometry);
    let mut ended = None;
    for k in 0..120 {
        let now = s(0.1 * k as f64);
        if let Some(e) = m.period(
            now,
            &TfBuffer::default(),
            &slots,
            Some(&step(now, t, driving)),
        ) {
            ended = Some(e);
            break;
        }
    }
    let e = ended.expect("it ends");
    assert!(
        matches!(e.outcome, Outcome::Failed(GoalFailure::NoProgress { .. })),
        "{e:?}"
    );
}
