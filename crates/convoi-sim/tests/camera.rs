//! The renderer uses the platform's camera model: a ground point lands on the
//! pixel the marking homography predicts.

mod common;

use convoi_core::frames::Pose2;
use convoi_sim::{PixelHit, Scenario, SimOptions, World};
use nalgebra::Point2;

/// An indoor floor with small magenta patches on the ground at `spots`.
fn patches(spots: &[(f64, f64)]) -> Scenario {
    let mut text = String::from(
        r#"
name = "patches"
family = "terrain"
start = { x = 0.0, y = 0.0, yaw_deg = 0.0 }
goal = { x = 8.0, y = 0.0 }
reference_route = [[0.0, 0.0], [8.0, 0.0]]

[[region]]
terrain = "sidewalk"
context = "terrain"
polygon = [[-10.0, -10.0], [20.0, -10.0], [20.0, 10.0], [-10.0, 10.0]]

[[region]]
terrain = "grass"
context = "terrain"
polygon = [[6.0, 3.0], [12.0, 3.0], [12.0, 8.0], [6.0, 8.0]]

[[wall]]
points = [[15.0, -10.0], [15.0, 10.0]]
height = 2.0
"#,
    );
    for (x, y) in spots {
        // A short thick line: a 12 cm × 6 cm capsule centred on the spot.
        text.push_str(&format!(
            "\n[[line]]\npoints = [[{}, {y}], [{}, {y}]]\nwidth = 0.06\ncolor = [255, 0, 255]\n",
            x - 0.03,
            x + 0.03
        ));
    }
    Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{e}"))
}

fn magenta_centroid(img: &image::RgbImage) -> Option<(f64, f64)> {
    let (mut n, mut su, mut sv) = (0usize, 0.0, 0.0);
    for (u, v, p) in img.enumerate_pixels() {
        // Haze tints far colours a little: near-magenta counts.
        let [r, g, b] = p.0;
        if r > 200 && g < 60 && b > 200 {
            n += 1;
            su += u as f64 + 0.5;
            sv += v as f64 + 0.5;
        }
    }
    (n > 0).then(|| (su / n as f64, sv / n as f64))
}

#[test]
fn a_ground_point_lands_where_the_homography_says() {
    let platform = common::turtlebot();
    let homography = platform
        .camera
        .homography()
        .unwrap_or_else(|e| panic!("{e}"));
    let poses = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 2.0, 0.5)];
    let spots = [(3.0, 0.5), (2.2, -1.0), (5.0, 1.6)];
    let mut checked = 0;
    for pose in poses {
        for &spot in &spots {
            // One patch per render, so the centroid is that patch's.
            let mut world = World::new(patches(&[spot]), &platform, SimOptions::default());
            world.set_robot_pose(pose);
            let p = pose.inverse_transform_point(Point2::new(spot.0, spot.1));
            let Some((u, v)) = homography.to_pixel(p.x, p.y) else {
                continue; // behind the camera from this pose
            };
            if !(0.0..1280.0).contains(&u) || !(0.0..720.0).contains(&v) {
                continue;
            }
            let img = world.render();
            assert_eq!(img.dimensions(), (1280, 720));
            let (cu, cv) =
                magenta_centroid(&img).unwrap_or_else(|| panic!("{spot:?}: no patch seen"));
            assert!(
                (cu - u).abs() < 1.0 && (cv - v).abs() < 1.0,
                "{spot:?} from {pose:?}: rendered at ({cu:.1}, {cv:.1}), homography ({u:.1}, {v:.1})"
            );
            match world.pixel_hit(u, v) {
                PixelHit::Ground(x, y) => assert!((x - spot.0).hypot(y - spot.1) < 0.01),
                other => panic!("{spot:?}: {other:?}"),
            }
            checked += 1;
        }
    }
    assert!(checked >= 4, "only {checked} spots on the image");
}

#[test]
fn pixels_know_what_they_show() {
    let platform = common::turtlebot();
    let homography = platform
        .camera
        .homography()
        .unwrap_or_else(|e| panic!("{e}"));
    let world = World::new(patches(&[]), &platform, SimOptions::default());
    // Sidewalk right ahead is paved; the grass patch up-left is not.
    let (u, v) = homography.to_pixel(2.0, 0.0).unwrap_or_default();
    assert_eq!(world.is_paved_pixel(u, v), Some(true));
    let (u, v) = homography.to_pixel(8.0, 5.0).unwrap_or_default();
    assert_eq!(world.is_paved_pixel(u, v), Some(false));
    // The top row looks over the wall at x = 15 (2 m tall) into the sky.
    assert_eq!(world.pixel_hit(640.0, 0.5), PixelHit::Sky);
    assert_eq!(world.is_paved_pixel(640.0, 0.5), None);
    // Just above the horizon (the camera is 0.5 m up), the wall.
    let (_, v_base) = homography.to_pixel(15.0, 0.0).unwrap_or_default();
    assert_eq!(world.pixel_hit(640.0, v_base - 5.0), PixelHit::Object);
    let frac = world.paved_fraction(640.0, 600.0, 200.0);
    assert_eq!(frac, Some(1.0));
}

#[test]
fn every_scenario_renders_in_both_views() {
    let platform = common::turtlebot();
    for (name, scenario) in convoi_sim::try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}")) {
        let world = World::new(scenario, &platform, SimOptions::default());
        let cam = common::small_camera(&platform, 160);
        let img = world.render_with(&cam);
        assert_eq!(img.dimensions(), (160, 90), "{name}");
        // Not a flat image: the view has ground and something else.
        let first = img.get_pixel(0, 0).0;
        assert!(img.pixels().any(|p| p.0 != first), "{name}: flat render");
        let map = world.render_top_down(10.0);
        let b = world.scenario().bounds();
        assert!(map.width() as f64 >= (b.max.0 - b.min.0) * 10.0, "{name}");
    }
}
