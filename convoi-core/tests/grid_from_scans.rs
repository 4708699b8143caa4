//! O_t from hand-made scans: walls, NaN, ±inf, max range, an offset lidar,
//! inflation and the distance field.

mod common;

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions, squared_distance_transform_brute_force};
use convoi_core::scan::LaserScan;

fn scan(angle_min: f32, inc: f32, ranges: Vec<f32>) -> LaserScan {
    LaserScan {
        angle_min,
        angle_max: angle_min + inc * (ranges.len().max(1) - 1) as f32,
        angle_increment: inc,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 8.0,
        ranges,
        intensities: vec![],
    }
}

fn occupied_cells(map: &convoi_core::grid::LocalMap) -> Vec<(usize, usize)> {
    let n = map.geometry().n();
    (0..n * n)
        .filter(|&i| map.occupied()[i] != 0)
        .map(|i| (i % n, i / n))
        .collect()
}

#[test]
fn wall_ahead_marks_the_cells_at_its_distance() {
    // 61 beams over ±30° to a wall 2 m ahead: range = 2 / cos(a).
    let inc = 1f32.to_radians();
    let ranges = (0..61)
        .map(|i| 2.0 / ((-30.0 + i as f32) * inc).cos())
        .collect();
    let mut b = GridBuilder::new(common::options(0.2));
    let mut map = b.new_map();
    let stats = b.build(&scan(-30.0 * inc, inc, ranges), &mut map).unwrap();
    assert_eq!(stats.hits, 61);
    let g = *map.geometry();
    for (ix, iy) in occupied_cells(&map) {
        let (x, y) = g.cell_center(ix, iy);
        assert!((x - 2.0).abs() <= 0.05, "cell at x = {x}");
        assert!(y.abs() <= 2.0 * 30f64.to_radians().tan() + 0.05);
    }
    // The wall is ~2 m from the robot, 1.8 m of clearance past the inflation.
    assert!((map.obstacle_distance(0.0, 0.0) - 2.0).abs() < 0.05);
    assert!((map.clearance(0.0, 0.0) - 1.8).abs() < 0.05);
    assert!(!map.is_free(1.9, 0.0));
    assert!(map.is_free(1.7, 0.0));
}

#[test]
fn special_range_values_follow_ros() {
    let inc = 0.1;
    let ranges = vec![
        f32::NAN,          // no information
        f32::INFINITY,     // nothing in range
        f32::NEG_INFINITY, // too close: dropped by default
        8.0,               // exactly range_max: no return
        9.5,               // beyond range_max
        0.05,              // below range_min
        3.0,               // the one real hit
    ];
    let mut b = GridBuilder::new(common::options(0.2));
    let mut map = b.new_map();
    let s = scan(0.0, inc, ranges.clone());
    let stats = b.build(&s, &mut map).unwrap();
    assert_eq!(stats.hits, 1);
    assert_eq!(stats.invalid, 2);
    assert_eq!(stats.no_return, 3);
    assert_eq!(stats.too_close, 1);
    assert_eq!(map.obstacle_count(), 1);
    let a = 6.0 * inc as f64;
    assert_eq!(
        occupied_cells(&map),
        vec![
            map.geometry()
                .cell_of(3.0 * a.cos(), 3.0 * a.sin())
                .unwrap()
        ]
    );

    // With too_close_is_obstacle, −inf marks an obstacle at range_min on its beam.
    let mut b = GridBuilder::new(GridOptions {
        too_close_is_obstacle: true,
        ..common::options(0.2)
    });
    let stats = b.build(&s, &mut map).unwrap();
    assert_eq!(stats.hits, 2);
    let a = 2.0 * inc as f64;
    let cell = map
        .geometry()
        .cell_of(0.1 * a.cos(), 0.1 * a.sin())
        .unwrap();
    assert!(occupied_cells(&map).contains(&cell));
}

#[test]
fn far_hits_outside_the_grid_are_counted_not_marked() {
    let mut b = GridBuilder::new(GridOptions {
        n: 40,
        ..common::options(0.2)
    });
    let mut map = b.new_map();
    // 40 × 0.05 m covers ±1 m: a hit at 3 m lies outside.
    let stats = b.build(&scan(0.0, 0.1, vec![3.0, 0.5]), &mut map).unwrap();
    assert_eq!((stats.hits, stats.hits_outside), (1, 1));
}

#[test]
fn offset_and_rotated_lidar_lands_in_the_robot_frame() {
    // Lidar 0.3 m ahead, 0.1 m right, turned 90° left: its beam at 0 rad, 1 m,
    // sees a point at (0.3, −0.1 + 1.0) in the robot frame.
    let mut b = GridBuilder::new(GridOptions {
        lidar_extrinsic: Pose2::new(0.3, -0.1, std::f64::consts::FRAC_PI_2),
        ..common::options(0.2)
    });
    let mut map = b.new_map();
    b.build(&scan(0.0, 0.1, vec![1.0]), &mut map).unwrap();
    assert_eq!(
        occupied_cells(&map),
        vec![map.geometry().cell_of(0.3, 0.9).unwrap()]
    );
}

#[test]
fn inflation_covers_exactly_the_robot_radius() {
    let mut b = GridBuilder::new(common::options(0.25));
    let mut map = b.new_map();
    b.build_from_points(&[(1.025, 0.025)], &mut map);
    let g = *map.geometry();
    let (ox, oy) = g.cell_center(
        g.cell_of(1.025, 0.025).unwrap().0,
        g.cell_of(1.025, 0.025).unwrap().1,
    );
    let n = g.n();
    for iy in 0..n {
        for ix in 0..n {
            let (x, y) = g.cell_center(ix, iy);
            let d = (x - ox).hypot(y - oy);
            assert_eq!(
                map.is_inflated_cell(ix, iy),
                d <= 0.25 + 1e-6,
                "cell ({ix}, {iy}) at {d}"
            );
        }
    }
}

#[test]
fn distance_field_of_a_scan_matches_brute_force() {
    use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
    let s = scan(
        &corridor_with_people(),
        Pose2::new(0.0, 0.2, 0.1),
        &LidarModel::full_circle(720),
    );
    let mut b = GridBuilder::new(GridOptions {
        n: 80,
        resolution: 0.1,
        ..common::options(0.2)
    });
    let mut map = b.new_map();
    b.build(&s, &mut map).unwrap();
    let brute = squared_distance_transform_brute_force(map.occupied(), 80, 80);
    for (d, sq) in map.distance().iter().zip(brute) {
        assert!((d - (sq as f32).sqrt() * 0.1).abs() < 1e-5);
    }
}

#[test]
fn bad_scan_header_is_an_error_and_keeps_the_map() {
    let mut b = GridBuilder::new(common::options(0.2));
    let mut map = b.new_map();
    b.build(&scan(0.0, 0.1, vec![1.0]), &mut map).unwrap();
    let before = map.occupied().to_vec();
    let err = b.build(&scan(0.0, 0.0, vec![2.0]), &mut map).unwrap_err();
    assert!(err.to_string().contains("angle_increment"));
    assert_eq!(map.occupied(), &before[..]);
}

#[test]
fn empty_all_nan_and_short_scans_are_no_scan() {
    use convoi_core::scan::ScanError;
    let mut b = GridBuilder::new(common::options(0.2));
    let mut map = b.new_map();
    b.build(&scan(0.0, 0.1, vec![1.0]), &mut map).unwrap();
    let before = map.occupied().to_vec();
    let inc = std::f32::consts::TAU / 720.0;
    let full = |ranges: Vec<f32>| LaserScan {
        angle_max: -std::f32::consts::PI + inc * 719.0,
        ..scan(-std::f32::consts::PI, inc, ranges)
    };

    let err = b.build(&full(vec![]), &mut map).unwrap_err();
    assert_eq!(err, ScanError::NoReadings);
    let err = b.build(&full(vec![f32::NAN; 720]), &mut map).unwrap_err();
    assert!(
        matches!(
            err,
            ScanError::MostlyInvalid {
                invalid: 720,
                missing: 0,
                beams: 720,
                ..
            }
        ),
        "{err:?}"
    );
    // 300 valid ranges where the angles imply 720: the beam count is a lie.
    let err = b.build(&full(vec![3.0; 300]), &mut map).unwrap_err();
    assert!(
        matches!(
            err,
            ScanError::BeamCount {
                present: 300,
                implied: Some(720),
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string()
            .contains("ranges has 300 beams, but angle_min = "),
        "{err}"
    );
    assert_eq!(map.occupied(), &before[..], "a rejected scan keeps the map");

    // Below the limit the scan is used, with its invalid beams counted.
    let mut ranges = vec![3.0; 720];
    ranges[..300].fill(f32::NAN);
    let stats = b.build(&full(ranges), &mut map).unwrap();
    assert_eq!((stats.invalid, stats.missing), (300, 0));
    // One beam short is the slack for drivers that round angle_max.
    let mut short = vec![3.0; 719];
    short[..100].fill(0.01); // below range_min: invalid too
    let stats = b.build(&full(short), &mut map).unwrap();
    assert_eq!((stats.invalid, stats.missing), (100, 1));
}

/// Issue #21 item 1: angles that say 720 beams (well, 719) over 360 ranges.
/// "Half missing" used to pass the mostly-invalid rule, and the obstacle
/// ahead was drawn at −90°.
#[test]
fn ranges_that_do_not_match_the_angles_are_refused_by_name() {
    use convoi_core::scan::ScanError;
    use std::f32::consts::PI;
    let mut b = GridBuilder::new(common::options(0.2));
    let mut map = b.new_map();
    let lie = LaserScan {
        angle_min: -PI,
        angle_max: PI - PI / 180.0,
        angle_increment: PI / 360.0,
        ..scan(-PI, PI / 360.0, vec![8.5; 360])
    };
    let err = b.build(&lie, &mut map).unwrap_err();
    assert!(
        matches!(
            err,
            ScanError::BeamCount {
                present: 360,
                implied: Some(719),
                ..
            }
        ),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.contains("ranges has 360 beams") && text.contains("imply 719"),
        "{text}"
    );
    // More ranges than the angles give is the same lie the other way.
    let long = LaserScan {
        ranges: vec![3.0; 40],
        ..scan(0.0, 0.1, vec![3.0; 20])
    };
    assert!(matches!(
        b.build(&long, &mut map).unwrap_err(),
        ScanError::BeamCount {
            present: 40,
            implied: Some(20),
            ..
        }
    ));
    // angle_max on the wrong side of angle_min (e.g. left at 0 by a driver)
    // implies no count at all.
    let backwards = LaserScan {
        angle_max: -1.0,
        ..scan(0.0, 0.1, vec![3.0; 20])
    };
    let err = b.build(&backwards, &mut map).unwrap_err();
    assert!(
        matches!(err, ScanError::BeamCount { implied: None, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("no beam count"), "{err}");
    // One more than the angles give is within the slack, as one fewer is.
    let one_more = LaserScan {
        ranges: vec![3.0; 21],
        ..scan(0.0, 0.1, vec![3.0; 20])
    };
    assert!(b.build(&one_more, &mut map).is_ok());
}

/// Issue #21 item 2: a range_max below what the robot needs to stop makes
/// every real return "no return"; with the platform's bound it is refused.
#[test]
fn a_range_max_too_short_to_stop_is_refused_by_name() {
    use convoi_core::scan::ScanError;
    let mut b = GridBuilder::new(GridOptions {
        min_range_max: 0.32,
        ..common::options(0.2)
    });
    let mut map = b.new_map();
    let short = LaserScan {
        range_min: 0.0,
        range_max: 0.01,
        ..scan(-0.5, 0.1, vec![2.0; 11])
    };
    let err = b.build(&short, &mut map).unwrap_err();
    assert_eq!(
        err,
        ScanError::RangeMaxTooShort {
            range_max: 0.01,
            needed: 0.32
        }
    );
    let text = err.to_string();
    assert!(
        text.contains("range_max = 0.01") && text.contains("0.320 m"),
        "{text}"
    );
    // At the bound it is used.
    let enough = LaserScan {
        range_max: 0.32,
        ..short
    };
    assert!(b.build(&enough, &mut map).is_ok());
}

/// The platform's grid options carry the stopping range of its planner.
#[test]
fn the_platform_bound_is_its_stopping_range() {
    let p = convoi_core::config::parse_platform("").expect("defaults are valid");
    let o = p.grid_options();
    assert_eq!(
        o.min_range_max,
        p.planner_params().stopping_range(p.robot.radius)
    );
    assert!(o.min_range_max > p.robot.radius, "{o:?}");
}
