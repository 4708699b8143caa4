//! The robot, collisions, pedestrians, odometry and determinism.

mod common;

use convoi_core::frames::Pose2;
use convoi_sim::{Body, OdomDrift, Scenario, SimOptions, World, builtin};

const HALL: &str = r#"
name = "hall"
family = "people"
start = { x = 0.0, y = 0.0, yaw_deg = 0.0 }
goal = { x = 1.5, y = -1.5 }
reference_route = [[0.0, 0.0], [1.5, -1.5]]

[[region]]
terrain = "indoor_floor"
context = "people"
polygon = [[-5.0, -5.0], [10.0, -5.0], [10.0, 5.0], [-5.0, 5.0]]

[[wall]]
points = [[2.0, -1.0], [2.0, 1.0]]

[[walker]]
path = [[0.0, 3.0], [4.0, 3.0]]
speed = 1.0
start_delay = 1.0
"#;

fn hall(extra: &str) -> Scenario {
    Scenario::from_toml(&format!("{HALL}\n{extra}")).unwrap_or_else(|e| panic!("{e}"))
}

fn run(world: &mut World, v: f64, w: f64, seconds: f64) {
    for _ in 0..(seconds / 0.1).round() as usize {
        world.step(v, w, 0.1);
    }
}

#[test]
fn driving_into_a_wall_is_one_collision_and_the_wall_holds() {
    let platform = common::turtlebot();
    let mut world = World::new(hall(""), &platform, SimOptions::default());
    run(&mut world, 0.3, 0.0, 10.0);
    let p = world.robot_pose();
    assert_eq!(world.collisions(), 1);
    assert_eq!(world.contacts(), &[Body::Wall(0)]);
    assert!(p.x <= 2.0 - 0.18 + 1e-9 && p.x > 1.7, "{p:?}");
    // Turn round and leave: no new collision; come back: a second one.
    run(&mut world, 0.0, 1.0, 3.2);
    run(&mut world, 0.3, 0.0, 2.0);
    assert_eq!(world.collisions(), 1);
    assert!(world.contacts().is_empty());
    run(&mut world, 0.0, 1.0, 3.2);
    run(&mut world, 0.3, 0.0, 10.0);
    assert_eq!(world.collisions(), 2);
}

#[test]
fn velocities_respect_the_platform_limits() {
    let platform = common::turtlebot();
    let mut world = World::new(hall(""), &platform, SimOptions::default());
    world.step(1.0, 5.0, 0.1);
    let (v, w) = world.robot_twist();
    assert!((v - 0.05).abs() < 1e-9, "a_v = 0.5 m/s²: {v}");
    assert!((w - 0.2).abs() < 1e-9, "a_w = 2 rad/s²: {w}");
    run(&mut world, 1.0, 5.0, 2.0);
    let (v, w) = world.robot_twist();
    assert!((v - 0.3).abs() < 1e-9 && (w - 1.0).abs() < 1e-9, "{v} {w}");
    // No reversing (min_linear_velocity = 0); NaN commands count as zero.
    run(&mut world, -1.0, f64::NAN, 2.0);
    assert_eq!(world.robot_twist(), (0.0, 0.0));
    let t = world.time();
    world.step(0.3, 0.0, -1.0);
    assert_eq!(world.time(), t);
}

#[test]
fn walkers_follow_their_paths() {
    let platform = common::turtlebot();
    let mut world = World::new(hall(""), &platform, SimOptions::default());
    let at = |w: &World| w.people()[0].position;
    assert_eq!(at(&world), (0.0, 3.0));
    run(&mut world, 0.0, 0.0, 1.0);
    assert!(at(&world).0.abs() < 1e-9, "waits for start_delay");
    run(&mut world, 0.0, 0.0, 2.0);
    let p = at(&world);
    assert!(
        (p.0 - 2.0).abs() < 1e-6 && (p.1 - 3.0).abs() < 1e-12,
        "{p:?}"
    );
    assert!((world.people()[0].velocity.0 - 1.0).abs() < 1e-6);
    // 4 m out, then back: at t = 7 s it has walked 6 m and is at x = 2 again.
    run(&mut world, 0.0, 0.0, 4.0);
    let p = at(&world);
    assert!((p.0 - 2.0).abs() < 1e-6, "{p:?}");
    assert!(world.people()[0].velocity.0 < 0.0);
}

#[test]
fn walkers_wait_for_the_robot_or_bump_into_it() {
    let platform = common::turtlebot();
    let mut world = World::new(hall(""), &platform, SimOptions::default());
    world.set_robot_pose(Pose2::new(3.0, 3.0, 0.0));
    run(&mut world, 0.0, 0.0, 6.0);
    let p = world.people()[0].position;
    assert!(p.0 < 3.0 - 0.25 - 0.18, "{p:?}");
    assert_eq!(world.collisions(), 0);

    let rude = HALL.replace(
        "start_delay = 1.0",
        "start_delay = 1.0\nstop_for_robot = false",
    );
    let scenario = Scenario::from_toml(&rude).unwrap_or_else(|e| panic!("{e}"));
    let mut world = World::new(scenario, &platform, SimOptions::default());
    world.set_robot_pose(Pose2::new(3.0, 3.0, 0.0));
    // It walks through the robot once on its way out (and again on its way back).
    run(&mut world, 0.0, 0.0, 4.0);
    assert_eq!(world.collisions(), 1);
    assert!(world.contacts().contains(&Body::Person(0)));
    run(&mut world, 0.0, 0.0, 2.5);
    assert_eq!(world.collisions(), 2);
}

#[test]
fn standing_groups_stand() {
    let platform = common::turtlebot();
    let scenario = builtin("people_group")
        .and_then(Result::ok)
        .unwrap_or_else(|| panic!("people_group"));
    let mut world = World::new(scenario, &platform, SimOptions::default());
    let before: Vec<_> = world
        .people()
        .iter()
        .filter(|p| p.group.is_some())
        .map(|p| p.position)
        .collect();
    run(&mut world, 0.0, 0.0, 5.0);
    let after: Vec<_> = world
        .people()
        .iter()
        .filter(|p| p.group.is_some())
        .map(|p| p.position)
        .collect();
    assert_eq!(before.len(), 2);
    assert_eq!(before, after);
    assert_eq!(world.context(), Some("people"));
}

#[test]
fn odometry_is_exact_unless_it_drifts() {
    let platform = common::turtlebot();
    let mut world = World::new(hall(""), &platform, SimOptions::default());
    run(&mut world, 0.2, 0.3, 4.0);
    let (o, p) = (world.odometry(), world.robot_pose());
    assert_eq!(o.pose, p);
    assert_eq!(o.stamp, world.time());
    assert_eq!((o.v, o.w), world.robot_twist());

    let drift = SimOptions {
        odom_drift: Some(OdomDrift {
            scale_error: 0.1,
            ..OdomDrift::default()
        }),
        ..SimOptions::default()
    };
    let mut world = World::new(hall(""), &platform, drift);
    run(&mut world, 0.3, 0.0, 5.0);
    let (o, p) = (world.odometry(), world.robot_pose());
    assert!((o.pose.x - 1.1 * p.x).abs() < 1e-9, "{o:?} {p:?}");
}

/// One run of a shipped scenario with noise and drift: scans, poses, odometry.
fn trace(seed: u64) -> (Vec<Vec<f32>>, Vec<Pose2>, Vec<Pose2>) {
    let platform = common::turtlebot();
    let scenario = builtin("people_group")
        .and_then(Result::ok)
        .unwrap_or_else(|| panic!("people_group"));
    let options = SimOptions {
        seed,
        odom_drift: Some(OdomDrift {
            scale_error: 0.01,
            yaw_bias: 0.001,
            linear_noise: 0.05,
            angular_noise: 0.02,
        }),
        ..SimOptions::default()
    };
    let mut world = World::new(scenario, &platform, options);
    let (mut scans, mut poses, mut odom) = (vec![], vec![], vec![]);
    for i in 0..60 {
        let w = if i < 30 { 0.2 } else { -0.3 };
        world.step(0.3, w, 0.1);
        if i % 10 == 0 {
            scans.push(world.scan().ranges);
        }
        poses.push(world.robot_pose());
        odom.push(world.odometry().pose);
    }
    (scans, poses, odom)
}

#[test]
fn same_seed_same_run() {
    let a = trace(7);
    let b = trace(7);
    assert_eq!(a.0, b.0, "scan ranges differ");
    assert_eq!(a.1, b.1, "poses differ");
    assert_eq!(a.2, b.2, "odometry differs");
    let c = trace(8);
    assert_ne!(a.0, c.0, "another seed draws other noise");
    assert_eq!(a.1, c.1, "the true motion does not depend on the seed");
    assert_ne!(a.2, c.2);
}
