//! Lidar ranges against hand-computed geometry.

mod common;

use convoi_core::frames::Pose2;
use convoi_sim::{Scenario, SimOptions, World};

const ROOM: &str = r#"
name = "lidar_room"
family = "corridor"
start = { x = 0.0, y = 0.0, yaw_deg = 0.0 }
goal = { x = 1.5, y = -1.0 }
reference_route = [[0.0, 0.0], [1.5, -1.0]]

[[region]]
terrain = "indoor_floor"
context = "corridor"
polygon = [[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]]

[[wall]]
points = [[4.0, -5.0], [4.0, 5.0]]

[[wall]]
points = [[-5.0, 2.0], [5.0, 2.0]]

[[obstacle]]
polygon = [[-3.0, -0.5], [-2.0, -0.5], [-2.0, 0.5], [-3.0, 0.5]]

[[group]]
members = [[0.0, -3.0], [-1.5, -3.0]]
radius = 0.25
"#;

fn room() -> Scenario {
    Scenario::from_toml(ROOM).unwrap_or_else(|e| panic!("{e}"))
}

fn exact() -> SimOptions {
    SimOptions {
        lidar_beams: 360,
        lidar_noise_std: 0.0,
        ..SimOptions::default()
    }
}

fn near(a: f32, b: f64) -> bool {
    (a as f64 - b).abs() < 1e-4
}

#[test]
fn ranges_match_the_geometry() {
    let platform = common::turtlebot();
    let mut world = World::new(room(), &platform, exact());
    let scan = world.scan();
    assert!(scan.validate().is_ok());
    assert_eq!(scan.ranges.len(), 360);
    assert!(near(scan.angle_min, -std::f64::consts::PI));
    assert!(near(scan.angle_increment, 1f64.to_radians()));
    // Beam i points at −180° + i°.
    let at = |deg: i32| scan.ranges[(deg + 180) as usize];
    assert!(near(at(0), 4.0), "ahead: {}", at(0));
    assert!(near(at(90), 2.0), "left: {}", at(90));
    assert!(near(at(45), 2.0 * 2f64.sqrt()), "45°: {}", at(45));
    assert!(
        near(at(-180), 2.0),
        "behind (box face at x = −2): {}",
        at(-180)
    );
    assert!(
        near(at(-90), 2.75),
        "person at 3 m, radius 0.25: {}",
        at(-90)
    );
    // 30° to the right: the wall x = 4 at 4 / cos 30°.
    assert!(near(at(-30), 4.0 / 30f64.to_radians().cos()), "{}", at(-30));
    // Down-left: nothing at all (no wall closes the room there).
    assert!(at(-150).is_infinite() && at(-150) > 0.0, "{}", at(-150));
}

#[test]
fn the_platform_extrinsic_and_range_limits_apply() {
    let mut platform = common::turtlebot();
    platform.lidar.x = 0.2;
    platform.lidar.yaw_deg = 90.0;
    let mut world = World::new(
        room(),
        &platform,
        SimOptions {
            lidar_range_max: 3.0,
            ..exact()
        },
    );
    let scan = world.scan();
    let at = |deg: i32| scan.ranges[(deg + 180) as usize];
    // The lidar's x axis points along world +y: the wall y = 2 is straight ahead.
    assert!(near(at(0), 2.0), "{}", at(0));
    // Its −90° beam points along world +x from x = 0.2: the wall is 3.8 m away, past range_max.
    assert_eq!(at(-90), f32::INFINITY);
    // Moving the robot moves the lidar.
    world.set_robot_pose(Pose2::new(2.0, 0.0, 0.0));
    let scan = world.scan();
    let at = |deg: i32| scan.ranges[(deg + 180) as usize];
    assert!(near(at(-90), 1.8), "{}", at(-90));
}

#[test]
fn noise_is_gaussian_with_the_configured_spread() {
    let platform = common::turtlebot();
    let mut world = World::new(
        room(),
        &platform,
        SimOptions {
            lidar_noise_std: 0.02,
            ..exact()
        },
    );
    let mut errors = Vec::new();
    for _ in 0..40 {
        let scan = world.scan();
        errors.push(scan.ranges[180] as f64 - 4.0);
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errors.len() as f64).sqrt();
    assert!(mean.abs() < 0.01, "mean {mean}");
    assert!((0.012..0.03).contains(&std), "std {std}");
}

#[test]
fn a_partial_field_of_view_has_beams_at_both_ends() {
    let platform = common::turtlebot();
    let mut world = World::new(
        room(),
        &platform,
        SimOptions {
            lidar_beams: 181,
            lidar_fov_deg: 180.0,
            ..exact()
        },
    );
    let scan = world.scan();
    assert!(near(scan.angle_min, -std::f64::consts::FRAC_PI_2));
    assert!(near(scan.angle_max, std::f64::consts::FRAC_PI_2));
    assert!(near(scan.ranges[90], 4.0));
    assert!(near(scan.ranges[180], 2.0));
}
