//! Analytic laser scans of tiny worlds made of wall segments and round
//! obstacles, for unit tests and benchmarks of the grid and planner, and a
//! plain lattice of markers for tests of what answers a marker table, and a
//! map built from obstacle points. (The
//! simulator crate has the full world; this is only enough geometry to make
//! exact, hand-checkable inputs.)

use crate::frames::Pose2;
use crate::grid::{GridBuilder, GridOptions, LocalMap};
use crate::marking::{Marker, MarkerTable};
use crate::scan::LaserScan;

/// A 10 m × 10 m map (200 cells of 5 cm, the robot in the middle) of
/// obstacle points in the robot frame, inflated by 0.2 m.
pub fn point_map(points: &[(f64, f64)]) -> LocalMap {
    let mut b = GridBuilder::new(GridOptions {
        n: 200,
        resolution: 0.05,
        inflation_radius: 0.2,
        lidar_extrinsic: Pose2::default(),
        too_close_is_obstacle: false,
        min_range_max: 0.0,
    });
    let mut m = b.new_map();
    b.build_from_points(points, &mut m);
    m
}

/// A marker table of `rows` × `columns` markers ahead of the robot, numbered
/// row by row from 1: row `r` at x = `row_spacing`·r, columns `column_spacing`
/// apart and centred on y = 0 (column 1 leftmost). Pixels are not filled in;
/// the image is 640 × 480, without MMVM.
pub fn marker_lattice(
    rows: usize,
    columns: usize,
    row_spacing: f64,
    column_spacing: f64,
) -> MarkerTable {
    let centre = 0.5 * (columns as f64 + 1.0);
    let mut markers = Vec::with_capacity(rows * columns);
    for row in 1..=rows {
        for column in 1..=columns {
            markers.push(Marker {
                number: markers.len() as u32 + 1,
                row,
                column,
                cell: None,
                point: (
                    row_spacing * row as f64,
                    column_spacing * (centre - column as f64),
                ),
                pixel: (0.0, 0.0),
                label_center: (0.0, 0.0),
                label_radius: 10.0,
                label_px: 12.0,
                beyond_grid: false,
            });
        }
    }
    MarkerTable {
        image_size: (640, 480),
        mmvm: false,
        markers,
        dropped: Vec::new(),
    }
}

/// A piece of a synthetic world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A wall from `a` to `b`.
    Segment {
        /// One end, metres.
        a: (f64, f64),
        /// The other end, metres.
        b: (f64, f64),
    },
    /// A round obstacle (a person seen from above, a pillar).
    Circle {
        /// Centre, metres.
        center: (f64, f64),
        /// Radius, metres.
        radius: f64,
    },
}

impl Shape {
    /// Distance along the ray from `o` in unit direction `d` to this shape, if it is hit.
    pub fn ray_distance(&self, o: (f64, f64), d: (f64, f64)) -> Option<f64> {
        match *self {
            Shape::Segment { a, b } => {
                let e = (b.0 - a.0, b.1 - a.1);
                let denom = d.0 * e.1 - d.1 * e.0;
                if denom.abs() < 1e-12 {
                    return None;
                }
                let w = (a.0 - o.0, a.1 - o.1);
                let t = (w.0 * e.1 - w.1 * e.0) / denom;
                let u = (w.0 * d.1 - w.1 * d.0) / denom;
                (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
            }
            Shape::Circle { center, radius } => {
                let w = (o.0 - center.0, o.1 - center.1);
                let b = w.0 * d.0 + w.1 * d.1;
                let c = w.0 * w.0 + w.1 * w.1 - radius * radius;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                [-b - sq, -b + sq].into_iter().find(|&t| t >= 0.0)
            }
        }
    }
}

/// How the synthetic lidar samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarModel {
    /// Number of beams.
    pub beams: usize,
    /// First beam angle, radians.
    pub angle_min: f64,
    /// Last beam angle, radians.
    pub angle_max: f64,
    /// Smallest valid range, metres.
    pub range_min: f64,
    /// Largest valid range, metres.
    pub range_max: f64,
}

impl LidarModel {
    /// A 360° lidar with `beams` beams and a 0.05–12 m range.
    pub fn full_circle(beams: usize) -> Self {
        let inc = std::f64::consts::TAU / beams as f64;
        Self {
            beams,
            angle_min: -std::f64::consts::PI,
            angle_max: std::f64::consts::PI - inc,
            range_min: 0.05,
            range_max: 12.0,
        }
    }
}

/// Scans `shapes` from a lidar at `pose` (in the world frame). Beams that hit
/// nothing within range read `+inf`.
pub fn scan(shapes: &[Shape], pose: Pose2, lidar: &LidarModel) -> LaserScan {
    let inc = if lidar.beams > 1 {
        (lidar.angle_max - lidar.angle_min) / (lidar.beams - 1) as f64
    } else {
        0.0
    };
    let ranges = (0..lidar.beams)
        .map(|i| {
            let a = pose.yaw + lidar.angle_min + inc * i as f64;
            let d = (a.cos(), a.sin());
            let hit = shapes
                .iter()
                .filter_map(|s| s.ray_distance((pose.x, pose.y), d))
                .filter(|&t| t >= lidar.range_min)
                .fold(f64::INFINITY, f64::min);
            if hit < lidar.range_max {
                hit as f32
            } else {
                f32::INFINITY
            }
        })
        .collect();
    LaserScan {
        angle_min: lidar.angle_min as f32,
        angle_max: lidar.angle_max as f32,
        angle_increment: inc as f32,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: lidar.range_min as f32,
        range_max: lidar.range_max as f32,
        ranges,
        intensities: Vec::new(),
    }
}

/// A straight corridor along +x with walls at y = ±`half_width`, from x = −10 to 40 m.
pub fn corridor(half_width: f64) -> Vec<Shape> {
    vec![
        Shape::Segment {
            a: (-10.0, half_width),
            b: (40.0, half_width),
        },
        Shape::Segment {
            a: (-10.0, -half_width),
            b: (40.0, -half_width),
        },
    ]
}

/// The benchmark world: a 2.5 m wide corridor with two people (0.25 m radius)
/// ahead of the robot, one left of centre at 2 m and one right of centre at 3.5 m.
pub fn corridor_with_people() -> Vec<Shape> {
    let mut shapes = corridor(1.25);
    shapes.push(Shape::Circle {
        center: (2.0, 0.5),
        radius: 0.25,
    });
    shapes.push(Shape::Circle {
        center: (3.5, -0.6),
        radius: 0.25,
    });
    shapes
}

/// A camera view of [`corridor`]-like worlds, for marking tests, benchmarks
/// and documentation images: a tiled floor, walls at y = ±`half_width` (2.5 m
/// tall), upright cylinders for people, a plain sky. Rendered by casting the
/// ray of every pixel, with the same camera model marking uses.
pub fn render_corridor(
    camera: &crate::camera::CameraModel,
    half_width: f64,
    people: &[((f64, f64), f64)],
) -> image::RgbImage {
    let k = camera.intrinsics;
    image::RgbImage::from_fn(k.width, k.height, |u, v| {
        let (o, d) = camera.pixel_ray(u as f64 + 0.5, v as f64 + 0.5);
        let mut best = (f64::INFINITY, image::Rgb([150u8, 190, 235]));
        // Floor.
        if d.z < -1e-9 {
            let s = -o.z / d.z;
            let (x, y) = (o.x + s * d.x, o.y + s * d.y);
            let tile = ((x / 0.5).floor() as i64 + (y / 0.5).floor() as i64).rem_euclid(2);
            let shade = if tile == 0 { 178 } else { 156 };
            best = (s, image::Rgb([shade, shade - 8, shade - 24]));
        }
        // Walls.
        for (wy, tone) in [
            (half_width, [196u8, 188, 168]),
            (-half_width, [176u8, 170, 152]),
        ] {
            if d.y.abs() > 1e-9 {
                let s = (wy - o.y) / d.y;
                let z = o.z + s * d.z;
                if s > 0.0 && s < best.0 && (0.0..2.5).contains(&z) {
                    let stripe = if (z * 10.0).floor() as i64 == 9 {
                        0.8
                    } else {
                        1.0
                    };
                    best = (s, image::Rgb(tone.map(|c| (c as f64 * stripe) as u8)));
                }
            }
        }
        // People: cylinders 1.7 m tall.
        for &((px, py), r) in people {
            let (ox, oy) = (o.x - px, o.y - py);
            let a = d.x * d.x + d.y * d.y;
            let b = ox * d.x + oy * d.y;
            let c = ox * ox + oy * oy - r * r;
            let disc = b * b - a * c;
            if a > 1e-12 && disc >= 0.0 {
                let s = (-b - disc.sqrt()) / a;
                let z = o.z + s * d.z;
                if s > 0.0 && s < best.0 && (0.0..1.7).contains(&z) {
                    let nx = (ox + s * d.x) / r;
                    let lit = 0.6 + 0.4 * nx.abs();
                    best = (
                        s,
                        image::Rgb([(40.0 * lit) as u8, (70.0 * lit) as u8, (160.0 * lit) as u8]),
                    );
                }
            }
        }
        best.1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_are_hand_checkable() {
        let wall = Shape::Segment {
            a: (2.0, -1.0),
            b: (2.0, 1.0),
        };
        assert!((wall.ray_distance((0.0, 0.0), (1.0, 0.0)).unwrap() - 2.0).abs() < 1e-12);
        assert!(wall.ray_distance((0.0, 0.0), (-1.0, 0.0)).is_none());
        let c = Shape::Circle {
            center: (3.0, 0.0),
            radius: 0.5,
        };
        assert!((c.ray_distance((0.0, 0.0), (1.0, 0.0)).unwrap() - 2.5).abs() < 1e-12);
        assert!(c.ray_distance((0.0, 0.0), (0.0, 1.0)).is_none());
    }

    #[test]
    fn corridor_scan_sees_walls_at_their_distance() {
        let s = scan(
            &corridor(1.0),
            Pose2::default(),
            &LidarModel::full_circle(720),
        );
        // Beam straight left (angle π/2) is index 540 of 720 starting at −π.
        let left = s.ranges[540];
        assert!((left - 1.0).abs() < 1e-3, "{left}");
        let ahead = s.ranges[360];
        assert!(ahead.is_infinite());
    }
}
