//! The ground-truth annotator (the simulator's stand-in for a VLM).

mod common;

use common::{catalogue, marked_frame, markers_now, turtlebot};
use convoi_core::frames::{Pose2, wrap_angle};
use convoi_sim::geometry::{polyline_length, polyline_point_at, polyline_project};
use convoi_sim::{Annotator, SimOptions, World, try_builtin_scenarios};
use nalgebra::Point2;

#[test]
fn is_labelled_as_a_stand_in() {
    let a = Annotator::default();
    assert_eq!(a.latency(), 5.0);
    let dbg = format!("{a:?}");
    assert!(
        dbg.contains("ground-truth annotator") && dbg.contains("stand-in for a VLM"),
        "{dbg}"
    );
    assert!(a.label().contains("stand-in for a VLM"));
    assert_eq!(Annotator::new(-1.0).latency(), 0.0);
}

/// Marking on rendered frames at poses along the reference route: every
/// pick lies on acceptable ground, and the robot gets picks at the start.
#[test]
fn picks_lie_on_acceptable_ground_in_every_scenario() {
    let platform = turtlebot();
    let cat = catalogue();
    let annotator = Annotator::default();
    for (name, scenario) in try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}")) {
        let route = scenario.reference_route().to_vec();
        let len = polyline_length(&route);
        let mut world = World::new(scenario, &platform, SimOptions::with_seed(1));
        for (k, frac) in [0.0, 0.35, 0.7].into_iter().enumerate() {
            let (p, dir) = polyline_point_at(&route, frac * len);
            let yaw = if k == 0 {
                world.scenario().start().yaw
            } else {
                dir.1.atan2(dir.0)
            };
            world.set_robot_pose(Pose2::new(p.0, p.1, yaw));
            let (image, table, pose) = marked_frame(&mut world, &platform, &cat, 320);
            assert_eq!(image.width(), 320);
            let picks = annotator.answer(&world, &table, pose);
            if k == 0 {
                assert!(
                    !picks.is_empty(),
                    "{name}: no picks at the start; table {table:?}"
                );
            }
            for n in picks {
                let m = table
                    .get(n)
                    .unwrap_or_else(|| panic!("{name}: {n} not on the image"));
                let w = pose.transform_point(Point2::new(m.point.0, m.point.1));
                assert!(
                    world.scenario().is_acceptable(w.x, w.y),
                    "{name} at {frac}: marker {n} at ({:.2}, {:.2}) is on unacceptable ground",
                    w.x,
                    w.y
                );
            }
        }
    }
}

/// The scenarios are drivable the way the annotator says: a plain
/// pure-pursuit follower of its answers (no planner) reaches every goal
/// without a collision, on acceptable ground, near the reference route.
#[test]
fn a_follower_of_its_answers_reaches_every_goal() {
    let platform = turtlebot();
    let cat = catalogue();
    let annotator = Annotator::new(0.0);
    for (name, scenario) in try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}")) {
        let route = scenario.reference_route().to_vec();
        let goal = scenario.goal();
        let mut world = World::new(scenario, &platform, SimOptions::with_seed(3));
        let mut path: Vec<(f64, f64)> = Vec::new();
        let mut last_query = f64::NEG_INFINITY;
        let (mut bad, mut samples, mut worst) = (0usize, 0usize, 0.0f64);
        while world.time() < 90.0 && world.distance_to_goal() > 0.3 {
            let p = world.robot_pose();
            let near_end = path
                .last()
                .is_none_or(|q| (q.0 - p.x).hypot(q.1 - p.y) < 2.0);
            if near_end && world.time() - last_query > 1.0 {
                let (table, pose) = markers_now(&mut world, &platform, &cat);
                let picks = annotator.answer(&world, &table, pose);
                if let Ok(pts) = table.path(&picks) {
                    let new: Vec<_> = pts
                        .iter()
                        .map(|q| {
                            let w = pose.transform_point(Point2::new(q.0, q.1));
                            (w.x, w.y)
                        })
                        .collect();
                    if !new.is_empty() {
                        path = new;
                    }
                }
                last_query = world.time();
                if path
                    .last()
                    .is_some_and(|q| (q.0 - goal.0).hypot(q.1 - goal.1) < 3.0)
                {
                    path.push(goal);
                }
            }
            while path.len() > 1 && (path[0].0 - p.x).hypot(path[0].1 - p.y) < 0.6 {
                path.remove(0);
            }
            let target = path.first().copied().unwrap_or(goal);
            let target = if world.distance_to_goal() < 1.0 {
                goal
            } else {
                target
            };
            let err = wrap_angle((target.1 - p.y).atan2(target.0 - p.x) - p.yaw);
            let v = if err.abs() > 0.8 { 0.05 } else { 0.3 };
            world.step(v, 2.0 * err, 0.1);
            let q = world.robot_pose();
            samples += 1;
            if !world.scenario().is_acceptable(q.x, q.y) {
                bad += 1;
            }
            worst = worst.max(polyline_project(&route, (q.x, q.y)).0);
        }
        assert!(
            world.distance_to_goal() <= 0.3,
            "{name}: stopped {:.2} m from the goal at {:?} after {:.0} s",
            world.distance_to_goal(),
            world.robot_pose(),
            world.time()
        );
        assert_eq!(world.collisions(), 0, "{name}: collided");
        assert!(
            bad * 50 <= samples,
            "{name}: {bad} of {samples} samples on unacceptable ground"
        );
        assert!(worst < 1.6, "{name}: {worst:.2} m from the reference route");
        eprintln!(
            "{name}: goal in {:.0} s, {bad}/{samples} unacceptable, worst {worst:.2} m",
            world.time()
        );
    }
}
