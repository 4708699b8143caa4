//! The ground-truth annotator (the simulator's stand-in for a VLM).

mod common;

use common::{catalogue, marked_frame, markers_now, turtlebot};
use convoi_core::frames::{Pose2, wrap_angle};
use convoi_sim::geometry::{polyline_length, polyline_point_at, polyline_project};
use convoi_sim::{Annotator, BehaviourKind, SimOptions, World, try_builtin_scenarios};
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
            let picks = annotator.answer(world.rules(), &table, pose);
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
/// without a collision, on acceptable ground, by the scenario's rules: never
/// in a forbidden region, never between a group's members, through the
/// preferred regions where there are any. (How far that is from the reference
/// route is printed, not asserted: the annotator never sees the route.)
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
        let (mut forbidden, mut preferred, mut between) = (0usize, 0usize, 0usize);
        let has_preferred = world
            .scenario()
            .behaviour_regions()
            .iter()
            .any(|b| b.kind == BehaviourKind::Preferred);
        while world.time() < 90.0 && world.distance_to_goal() > 0.3 {
            let p = world.robot_pose();
            let near_end = path
                .last()
                .is_none_or(|q| (q.0 - p.x).hypot(q.1 - p.y) < 2.0);
            if near_end && world.time() - last_query > 1.0 {
                let (table, pose) = markers_now(&mut world, &platform, &cat);
                let picks = annotator.answer(world.rules(), &table, pose);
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
            if world
                .scenario()
                .behaviour_at(q.x, q.y, BehaviourKind::Forbidden)
            {
                forbidden += 1;
            }
            if world
                .scenario()
                .behaviour_at(q.x, q.y, BehaviourKind::Preferred)
            {
                preferred += 1;
            }
            if world
                .scenario()
                .passes_between_group((p.x, p.y), (q.x, q.y))
            {
                between += 1;
            }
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
        assert_eq!(
            forbidden, 0,
            "{name}: {forbidden} samples in a forbidden region"
        );
        assert_eq!(between, 0, "{name}: passed between a group's members");
        assert!(
            !has_preferred || preferred > 0,
            "{name}: never in a preferred region"
        );
        eprintln!(
            "{name}: goal in {:.0} s, {bad}/{samples} unacceptable, {preferred}/{samples} preferred, \
             {worst:.2} m from the reference route at worst",
            world.time()
        );
    }
}

/// The annotator cannot reach the reference route (it sees the world only
/// through `RulesView`, which has no way to it): the same scenario with a
/// different reference route gets the same answers, marker for marker, at
/// the same poses. An annotator that picked near the route (as it did
/// before behaviour regions) answers differently for these routes.
#[test]
fn its_answers_do_not_depend_on_the_reference_route() {
    let platform = turtlebot();
    let cat = catalogue();
    let annotator = Annotator::new(0.0);
    // Each scenario with a route on the other side of what it asks for.
    let cases = [
        (
            "corridor_right",
            "[[0.0, 0.0], [2.5, -0.9], [18.0, -0.9], [20.0, 0.0]]",
            "[[0.0, 0.0], [2.5, 0.9], [18.0, 0.9], [20.0, 0.0]]",
        ),
        (
            "people_group",
            "[[0.0, 0.0], [3.5, -2.3], [8.5, -2.3], [12.0, 0.0]]",
            "[[0.0, 0.0], [3.5, 2.0], [8.5, 2.0], [12.0, 0.0]]",
        ),
        (
            "detour_left",
            "[[0.0, 0.0], [4.0, 2.9], [8.0, 2.9], [11.0, 0.0]]",
            "[[0.0, 0.0], [4.0, -2.9], [8.0, -2.9], [11.0, 0.0]]",
        ),
    ];
    let text_of = |name: &str| {
        convoi_sim::BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| t.to_string())
            .unwrap_or_else(|| panic!("no built-in scenario {name}"))
    };
    let mut compared = 0;
    let mut differing_routes = 0;
    for (name, route, other) in cases {
        let text = text_of(name);
        assert!(
            text.contains(&format!("reference_route = {route}")),
            "{name}: the route in the file changed"
        );
        let changed = text.replace(
            &format!("reference_route = {route}"),
            &format!("reference_route = {other}"),
        );
        let a = convoi_sim::Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{e}"));
        let b = convoi_sim::Scenario::from_toml(&changed).unwrap_or_else(|e| panic!("{e}"));
        if a.reference_route() != b.reference_route() {
            differing_routes += 1;
        }
        let start = a.start();
        let goal = a.goal();
        let mut wa = World::new(a, &platform, SimOptions::with_seed(5));
        let mut wb = World::new(b, &platform, SimOptions::with_seed(5));
        // Poses on the straight line to the goal (not on either route).
        for frac in [0.0, 0.25, 0.45, 0.65] {
            let pose = Pose2::new(
                start.x + frac * (goal.0 - start.x),
                start.y + frac * (goal.1 - start.y),
                (goal.1 - start.y).atan2(goal.0 - start.x),
            );
            wa.set_robot_pose(pose);
            wb.set_robot_pose(pose);
            let (_, ta, pa) = marked_frame(&mut wa, &platform, &cat, 320);
            let (_, tb, pb) = marked_frame(&mut wb, &platform, &cat, 320);
            assert_eq!(ta, tb, "{name}: the marked images differ");
            let ans_a = annotator.answer(wa.rules(), &ta, pa);
            let ans_b = annotator.answer(wb.rules(), &tb, pb);
            assert_eq!(
                ans_a, ans_b,
                "{name} at {frac}: the answer follows the route"
            );
            assert_eq!(
                annotator.verdicts(wa.rules(), &ta, pa),
                annotator.verdicts(wb.rules(), &tb, pb),
                "{name} at {frac}"
            );
            compared += 1;
        }
    }
    assert_eq!(differing_routes, 3, "the routes were not changed");
    assert_eq!(compared, 12);
}
