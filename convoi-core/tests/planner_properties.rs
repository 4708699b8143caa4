//! Properties of the DWA planner on random worlds (proptest): safety, the
//! dynamic window, braking, straight corridors and reference following.

mod common;

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, LocalMap};
use convoi_core::planner::window::DynamicWindow;
use convoi_core::planner::{PlanInput, PlanOutcome, Planner, PlannerParams, rollout::pose_at};
use convoi_core::synthetic::{Shape, corridor};
use proptest::prelude::*;

/// Up to six round obstacles between 0.5 and 4 m from the robot, maybe a wall.
fn world() -> impl Strategy<Value = Vec<Shape>> {
    let circle = (0.5f64..4.0, -3.1f64..3.1, 0.08f64..0.5).prop_map(|(d, a, r)| Shape::Circle {
        center: (d * a.cos(), d * a.sin()),
        radius: r,
    });
    let wall = (0.4f64..3.0, -3.1f64..3.1, 0.5f64..4.0).prop_map(|(d, a, len)| {
        let (c, s) = (a.cos(), a.sin());
        let (px, py) = (d * c, d * s);
        Shape::Segment {
            a: (px - s * len / 2.0, py + c * len / 2.0),
            b: (px + s * len / 2.0, py - c * len / 2.0),
        }
    });
    (prop::collection::vec(circle, 0..6), prop::option::of(wall)).prop_map(|(mut v, w)| {
        v.extend(w);
        v
    })
}

/// Planner parameters around the paper's, with horizons and speeds that make braking matter.
fn params() -> impl Strategy<Value = PlannerParams> {
    (
        0.2f64..1.5,
        0.2f64..2.0,
        0.3f64..3.0,
        5usize..25,
        5usize..45,
    )
        .prop_map(|(v_max, a_v, horizon, nv, nw)| {
            let mut p = PlannerParams::default();
            p.limits.v_max = v_max;
            p.limits.a_v = a_v;
            p.horizon = horizon;
            p.linear_samples = nv;
            p.angular_samples = nw;
            p
        })
}

/// Fine samples along the arc of (v, ω) for arc lengths in [0, length].
fn arc_points(v: f64, w: f64, length: f64) -> impl Iterator<Item = (f64, f64)> {
    let n = (length / 0.005).ceil() as usize;
    (1..=n).map(move |i| {
        let s = (i as f64 * 0.005).min(length);
        let (x, y, _) = pose_at(v.signum(), w / v.abs().max(1e-9), s);
        (x, y)
    })
}

fn inputs<'a>(map: &'a LocalMap, velocity: (f64, f64), goal: (f64, f64)) -> PlanInput<'a> {
    PlanInput {
        map,
        velocity,
        goal,
        reference: &[],
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn chosen_command_is_safe_reachable_and_can_brake(
        shapes in world(),
        params in params(),
        v_frac in 0.0f64..1.0,
        w_now in -1.0f64..1.0,
        goal_angle in -3.1f64..3.1,
        goal_dist in 1.0f64..8.0,
    ) {
        let mut builder = GridBuilder::new(common::options(0.25));
        let map = common::map_at(&mut builder, &shapes, Pose2::default());
        let mut planner = Planner::new(params);
        let velocity = (v_frac * params.limits.v_max, w_now);
        let goal = (goal_dist * goal_angle.cos(), goal_dist * goal_angle.sin());
        let report = planner.plan(&inputs(&map, velocity, goal));
        let res = map.geometry().resolution();
        if let PlanOutcome::Drive { command, .. } = report.outcome {
            let (v, w) = (command.v, command.w);
            // Within the dynamic window of the current velocity.
            let window = DynamicWindow::new(velocity.0, velocity.1, &params.limits, params.control_period);
            prop_assert!(window.contains(v, w), "{command:?} outside {window:?}");
            // Never touches an inflated obstacle at the rollout's points (closed form).
            for (x, y) in common::rollout(&params, v, w) {
                prop_assert!(map.is_free(x, y), "rollout of {command:?} hits ({x:.3}, {y:.3})");
            }
            // Brakes in time: along its curve, the stopping distance at full braking is
            // free (checked every 5 mm, within the grid's one-cell discretisation).
            if v.abs() > 1e-6 {
                let stop = v * v / (2.0 * params.limits.a_v);
                for (x, y) in arc_points(v, w, stop) {
                    prop_assert!(
                        map.obstacle_distance(x, y) > map.inflation_radius() - 1.5 * res,
                        "braking from {command:?} over {stop:.3} m reaches ({x:.3}, {y:.3})"
                    );
                }
            }
        }
        prop_assert_eq!(report.evaluated, params.linear_samples * params.angular_samples);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn goes_straight_down_an_empty_corridor(half_width in 0.6f64..2.0, v0 in 0.0f64..0.3) {
        let shapes = corridor(half_width);
        let params = PlannerParams::default();
        let mut planner = Planner::new(params);
        let mut builder = GridBuilder::new(common::options(0.25));
        let mut pose = Pose2::default();
        let mut vel = (v0, 0.0);
        for _ in 0..40 {
            let map = common::map_at(&mut builder, &shapes, pose);
            let goal = pose.inverse_transform_point(nalgebra::Point2::new(30.0, 0.0));
            let cmd = planner.plan(&inputs(&map, vel, (goal.x, goal.y))).outcome.command();
            pose = common::step(pose, cmd.v, cmd.w, params.control_period);
            vel = (cmd.v, cmd.w);
            prop_assert!(pose.y.abs() < 0.05 && pose.yaw.abs() < 0.05, "drifted to {pose:?}");
        }
        prop_assert!(pose.x > 0.6, "made no progress: {pose:?}");
        prop_assert!(vel.0 > 0.25, "did not speed up: {vel:?}");
    }

    #[test]
    fn moves_toward_the_reference_side(y_ref in prop_oneof![-2.0f64..-0.5, 0.5f64..2.0], v0 in 0.0f64..0.3) {
        let params = PlannerParams::default();
        let mut builder = GridBuilder::new(common::options(0.25));
        let empty = common::map_at(&mut builder, &[], Pose2::default());
        let run = |reference_world: &[(f64, f64)]| {
            let mut planner = Planner::new(params);
            let mut pose = Pose2::default();
            let mut vel = (v0, 0.0);
            let mut reference = Vec::new();
            for _ in 0..40 {
                reference.clear();
                reference.extend(reference_world.iter().map(|&(x, y)| {
                    let p = pose.inverse_transform_point(nalgebra::Point2::new(x, y));
                    (p.x, p.y)
                }));
                let goal = pose.inverse_transform_point(nalgebra::Point2::new(10.0, 0.0));
                let report = planner.plan(&PlanInput { map: &empty, velocity: vel, goal: (goal.x, goal.y), reference: &reference });
                let cmd = report.outcome.command();
                pose = common::step(pose, cmd.v, cmd.w, params.control_period);
                vel = (cmd.v, cmd.w);
            }
            pose
        };
        let with = run(&[(3.0, y_ref), (5.5, y_ref)]);
        prop_assert!(with.y * y_ref.signum() > 0.1, "reference at y = {y_ref}, robot ended at {with:?}");
        let without = run(&[]);
        prop_assert!(without.y.abs() < 0.01, "no reference, robot ended at {without:?}");
    }
}

#[test]
fn no_admissible_velocity_is_a_clear_outcome() {
    // The robot inside an obstacle ring: every rollout starts in an inflated cell.
    let ring: Vec<(f64, f64)> = (0..64)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 64.0;
            (0.15 * a.cos(), 0.15 * a.sin())
        })
        .collect();
    let mut builder = GridBuilder::new(common::options(0.25));
    let mut map = builder.new_map();
    builder.build_from_points(&ring, &mut map);
    for (policy, expect_turn) in [
        (convoi_core::planner::NoAdmissiblePolicy::Stop, false),
        (
            convoi_core::planner::NoAdmissiblePolicy::RotateInPlace,
            true,
        ),
    ] {
        let params = PlannerParams {
            no_admissible: policy,
            ..PlannerParams::default()
        };
        let mut planner = Planner::new(params);
        let report = planner.plan(&inputs(&map, (0.1, 0.0), (0.0, 3.0)));
        let PlanOutcome::NoAdmissible {
            command,
            policy: used,
        } = report.outcome
        else {
            panic!("expected NoAdmissible, got {:?}", report.outcome);
        };
        assert_eq!(used, policy);
        assert_eq!(report.admissible, 0);
        assert_eq!(command.v, 0.0);
        // Goal to the left: rotate left within the window (0 + a_w · T).
        assert_eq!(command.w > 0.0, expect_turn, "{command:?}");
        assert!(command.w <= params.limits.a_w * params.control_period + 1e-12);
    }
}

#[test]
fn goal_reached_stops() {
    let mut builder = GridBuilder::new(common::options(0.25));
    let map = common::map_at(&mut builder, &[], Pose2::default());
    let mut planner = Planner::new(PlannerParams::default());
    let report = planner.plan(&inputs(&map, (0.2, 0.0), (0.1, 0.05)));
    assert_eq!(report.outcome, PlanOutcome::GoalReached);
    assert_eq!(report.outcome.command().v, 0.0);
}

#[test]
fn reference_cost_only_while_goal_in_view() {
    let mut builder = GridBuilder::new(common::options(0.25));
    let map = common::map_at(&mut builder, &[], Pose2::default());
    let mut planner = Planner::new(PlannerParams::default());
    let reference = [(2.5, 1.0)];
    let ahead = planner.plan(&PlanInput {
        map: &map,
        velocity: (0.2, 0.0),
        goal: (5.0, 0.0),
        reference: &reference,
    });
    assert_eq!(ahead.reference_target, Some((2.5, 1.0)));
    assert!(matches!(
        ahead.outcome,
        PlanOutcome::Drive {
            used_reference: true,
            ..
        }
    ));
    // Goal behind the robot: |θ_goal| > θ_fov, plain Q1.
    let behind = planner.plan(&PlanInput {
        map: &map,
        velocity: (0.2, 0.0),
        goal: (-5.0, 0.5),
        reference: &reference,
    });
    assert_eq!(behind.reference_target, None);
    assert!(matches!(
        behind.outcome,
        PlanOutcome::Drive {
            used_reference: false,
            ..
        }
    ));
}

/// A fast robot with a horizon shorter than its stopping time drives at a wall:
/// Fox et al.'s braking rule must keep it slow enough to stop in time.
#[test]
fn brakes_in_time_toward_a_wall() {
    let mut params = PlannerParams::default();
    params.limits.v_max = 1.0;
    params.limits.a_v = 0.5;
    params.horizon = 0.5;
    params.dt = 0.05;
    let wall = [Shape::Segment {
        a: (2.5, -3.0),
        b: (2.5, 3.0),
    }];
    let mut planner = Planner::new(params);
    let mut builder = GridBuilder::new(common::options(0.25));
    let (mut pose, mut v) = (Pose2::default(), 0.4);
    let period = params.control_period;
    for _ in 0..200 {
        let map = common::map_at(&mut builder, &wall, pose);
        let goal = pose.inverse_transform_point(nalgebra::Point2::new(6.0, 0.0));
        let cmd = planner
            .plan(&inputs(&map, (v, 0.0), (goal.x, goal.y)))
            .outcome
            .command();
        // The base follows the command within its acceleration limit.
        let v_next = cmd.v.clamp(
            v - params.limits.a_v * period,
            v + params.limits.a_v * period,
        );
        for k in 1..=10 {
            let t = period * k as f64 / 10.0;
            let (x, _, _) = pose_at(v + (v_next - v) * t / period, 0.0, t);
            assert!(
                pose.x + x < 2.5 - 0.25 + 0.05,
                "hit the inflated wall at x = {:.3} with v = {v:.2}",
                pose.x + x
            );
        }
        pose = common::step(pose, 0.5 * (v + v_next), 0.0, period);
        v = v_next;
    }
    assert!(pose.x > 1.5, "stopped far too early at {pose:?}");
}

#[test]
fn a_goal_that_is_not_a_point_never_drives() {
    // It used to score every sample NaN and return the first sample unchecked.
    let mut b = GridBuilder::new(common::options(0.2));
    let map = common::map_at(&mut b, &corridor(0.6), Pose2::default());
    let mut planner = Planner::new(PlannerParams::default());
    for goal in [(f64::NAN, 0.0), (0.0, f64::INFINITY), (f64::NAN, f64::NAN)] {
        let report = planner.plan(&inputs(&map, (0.3, 0.0), goal));
        assert!(
            matches!(report.outcome, PlanOutcome::NoAdmissible { .. }),
            "{goal:?}: {:?}",
            report.outcome
        );
        assert_eq!(report.outcome.command().v, 0.0);
        assert_eq!(report.outcome.command().w, 0.0);
    }
}

#[test]
fn a_speed_cap_keeps_every_command_below_it_and_lifting_it_speeds_up_again() {
    let shapes = corridor(1.5);
    let params = PlannerParams::default();
    let mut planner = Planner::new(params);
    let mut builder = GridBuilder::new(common::options(0.25));
    let cap = 0.5 * params.limits.v_max;
    planner.set_speed_cap(Some(cap));
    let (mut pose, mut vel) = (Pose2::default(), (0.0, 0.0));
    let mut fastest: f64 = 0.0;
    for k in 0..80 {
        if k == 40 {
            planner.set_speed_cap(None);
        }
        let map = common::map_at(&mut builder, &shapes, pose);
        let goal = pose.inverse_transform_point(nalgebra::Point2::new(30.0, 0.0));
        let cmd = planner
            .plan(&inputs(&map, vel, (goal.x, goal.y)))
            .outcome
            .command();
        if k < 40 {
            assert!(cmd.v.abs() <= cap + 1e-12, "step {k}: {cmd:?} above {cap}");
        }
        fastest = fastest.max(cmd.v);
        pose = common::step(pose, cmd.v, cmd.w, params.control_period);
        vel = (cmd.v, cmd.w);
    }
    assert!(
        fastest > cap + 0.05,
        "never faster once the cap is lifted: {fastest}"
    );
    // Nonsense is no cap.
    planner.set_speed_cap(Some(f64::NAN));
    assert_eq!(planner.speed_cap(), None);
}
