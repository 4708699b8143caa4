use super::*;
use crate::frames::Pose2;
use crate::time::Stamp;
use std::f64::consts::PI;

#[test]
fn the_goal_is_reached_at_its_position_and_then_its_heading() {
    let mut c = GoalChecker::new(0.25, 0.25);
    let goal = (5.0, 0.0);
    assert_eq!(
        c.check(1, Pose2::new(4.0, 0.0, 0.0), goal, Some(PI / 2.0)),
        GoalCheck::Far
    );
    let at = Pose2::new(4.9, 0.0, 0.0);
    let GoalCheck::Turn { yaw_error } = c.check(1, at, goal, Some(PI / 2.0)) else {
        panic!("at the position, heading off by 90°");
    };
    assert!((yaw_error - PI / 2.0).abs() < 1e-12);
    // Stateful: drifting just outside the tolerance while turning keeps the goal.
    let drifted = Pose2::new(4.7, 0.0, 1.4);
    assert_eq!(
        c.check(1, drifted, goal, Some(PI / 2.0)),
        GoalCheck::Reached
    );
    // A new goal starts over.
    assert_eq!(c.check(2, drifted, goal, Some(PI / 2.0)), GoalCheck::Far);
    // Without a heading, the position is enough.
    assert_eq!(c.check(3, at, goal, None), GoalCheck::Reached);
    // Across ±π the short way: goal at 179°, robot at −179° is 2° off.
    let mut c = GoalChecker::new(0.25, 0.1);
    let robot = Pose2::new(4.9, 0.0, (-179f64).to_radians());
    assert_eq!(
        c.check(4, robot, goal, Some(179f64.to_radians())),
        GoalCheck::Reached
    );
    let mut c = GoalChecker::new(0.25, 0.01);
    let robot = Pose2::new(4.9, 0.0, (-179f64).to_radians());
    let GoalCheck::Turn { yaw_error } = c.check(5, robot, goal, Some(179f64.to_radians())) else {
        panic!();
    };
    assert!((yaw_error + 2f64.to_radians()).abs() < 1e-9, "{yaw_error}");
    // NaN is never reached.
    let mut c = GoalChecker::new(0.25, 0.25);
    assert_eq!(
        c.check(6, Pose2::new(f64::NAN, 0.0, 0.0), goal, None),
        GoalCheck::Far
    );
}

#[test]
fn turning_in_place_is_fast_far_off_and_stops_at_the_heading() {
    let (w_max, a_w, period) = (1.0, 2.0, 0.1);
    assert_eq!(rotate_in_place(PI, w_max, a_w, period), 1.0);
    assert_eq!(rotate_in_place(-PI, w_max, a_w, period), -1.0);
    // 0.1 rad off: √(2·2·0.1) = 0.63 rad/s, and at most 0.1 / 0.1 = 1.
    assert!((rotate_in_place(0.1, w_max, a_w, period) - 0.4f64.sqrt()).abs() < 1e-12);
    // 0.01 rad off: within one period, 0.1 rad/s.
    assert!((rotate_in_place(0.01, w_max, a_w, period) - 0.1).abs() < 1e-12);
    assert_eq!(rotate_in_place(f64::NAN, w_max, a_w, period), 0.0);
    // Simulated: the heading is reached from 90° and the turn stops there.
    let (mut yaw, mut w) = (0.0f64, 0.0f64);
    let target = PI / 2.0;
    for _ in 0..100 {
        let want = rotate_in_place(target - yaw, w_max, a_w, period);
        w = want.clamp(w - a_w * period, w + a_w * period);
        yaw += w * period;
    }
    assert!((yaw - target).abs() < 0.02 && w.abs() < 0.2, "{yaw} {w}");
}

#[test]
fn no_progress_in_the_window_fails_and_moving_resets_it() {
    let mut p = ProgressChecker::new(0.5, 10.0);
    let s = Stamp::from_secs_f64;
    assert!(p.check(Pose2::new(0.0, 0.0, 0.0), s(0.0)).is_ok());
    assert!(p.check(Pose2::new(0.4, 0.0, 0.0), s(9.0)).is_ok());
    assert!(
        p.check(Pose2::new(0.6, 0.0, 0.0), s(9.5)).is_ok(),
        "0.6 m: progress"
    );
    assert!(p.check(Pose2::new(0.7, 0.0, 0.0), s(19.0)).is_ok());
    let waited = p.check(Pose2::new(0.7, 0.0, 0.0), s(19.6)).unwrap_err();
    assert!((waited - 10.1).abs() < 1e-9, "{waited}");
    p.reset();
    assert!(p.check(Pose2::new(0.7, 0.0, 0.0), s(30.0)).is_ok());
}

#[test]
fn a_speed_limit_caps_the_speed_as_nav2_means_it() {
    let pct = |limit| SpeedLimit {
        percentage: true,
        limit,
    };
    let abs = |limit| SpeedLimit {
        percentage: false,
        limit,
    };
    assert_eq!(pct(50.0).cap(0.4), Ok(Some(0.2)));
    assert_eq!(pct(0.0).cap(0.4), Ok(None), "0 = no limit");
    assert_eq!(abs(0.1).cap(0.4), Ok(Some(0.1)));
    assert_eq!(
        abs(3.0).cap(0.4),
        Ok(Some(0.4)),
        "never above the platform's"
    );
    assert_eq!(pct(150.0).cap(0.4), Err(SpeedLimitError::AboveFull(150.0)));
    assert!(abs(-1.0).cap(0.4).is_err() && abs(f64::NAN).cap(0.4).is_err());
}
