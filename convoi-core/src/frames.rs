//! Coordinate frames.
//!
//! Robot frame: x forward, y left, z up. Poses are planar (x, y, yaw). The
//! transforms are nalgebra isometries; [`Pose2`] is the small value type the
//! rest of the code passes around and converts to an isometry when needed.

use nalgebra::{Isometry2, Point2, Vector2};
use serde::{Deserialize, Serialize};

/// A planar pose: position in metres and heading (yaw) in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians, counter-clockwise from +x.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its parts.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The pose as the isometry that maps points of the child frame into the parent frame.
    pub fn to_isometry(self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.yaw)
    }

    /// The pose of an isometry.
    pub fn from_isometry(iso: &Isometry2<f64>) -> Self {
        Self::new(
            iso.translation.vector.x,
            iso.translation.vector.y,
            iso.rotation.angle(),
        )
    }

    /// Maps a point given in this pose's frame into the parent frame.
    pub fn transform_point(self, p: Point2<f64>) -> Point2<f64> {
        let (s, c) = self.yaw.sin_cos();
        Point2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// Maps a point given in the parent frame into this pose's frame.
    pub fn inverse_transform_point(self, p: Point2<f64>) -> Point2<f64> {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        Point2::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// `self ∘ other`: the pose `other` (given in this pose's frame) expressed in the parent frame.
    pub fn compose(self, other: Pose2) -> Pose2 {
        let p = self.transform_point(Point2::new(other.x, other.y));
        Pose2::new(p.x, p.y, wrap_angle(self.yaw + other.yaw))
    }

    /// The inverse pose.
    pub fn inverse(self) -> Pose2 {
        Pose2::from_isometry(&self.to_isometry().inverse())
    }

    /// Whether every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Largest |x| or |y| of a position convoi accepts from outside (an
/// odometry pose, a goal), metres: 10⁶ m (1000 km) is beyond any run, yet
/// small enough that an f64 there still resolves 10⁻⁹ m and every distance
/// the planner squares stays finite. A position beyond it is refused where
/// its message is converted, naming the field and the value.
pub const MAX_POSITION: f64 = 1e6;

/// Whether (x, y) is finite and within [`MAX_POSITION`] on both axes.
pub fn position_in_bounds(x: f64, y: f64) -> bool {
    x.abs() <= MAX_POSITION && y.abs() <= MAX_POSITION
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut r = a % TAU;
    if r <= -PI {
        r += TAU;
    } else if r > PI {
        r -= TAU;
    }
    r
}

/// The yaw (rotation about z) of the unit quaternion (x, y, z, w), as ROS's
/// `tf2::getYaw` computes it; `None` when the quaternion is not finite or has
/// no length.
pub fn yaw_from_quaternion(x: f64, y: f64, z: f64, w: f64) -> Option<f64> {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return None;
    }
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    Some((2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)))
}

/// The unit quaternion (x, y, z, w) of a rotation by `yaw` about z.
pub fn quaternion_from_yaw(yaw: f64) -> (f64, f64, f64, f64) {
    let h = 0.5 * yaw;
    (0.0, 0.0, h.sin(), h.cos())
}

#[cfg(test)]
mod tests {
    #[test]
    fn yaw_quaternion_round_trip() {
        for k in -6..=6 {
            let yaw = k as f64 * 0.5;
            let (x, y, z, w) = quaternion_from_yaw(yaw);
            let back = yaw_from_quaternion(x, y, z, w).unwrap();
            assert!(wrap_angle(back - yaw).abs() < 1e-12, "{yaw} -> {back}");
        }
        assert_eq!(yaw_from_quaternion(0.0, 0.0, 0.0, 0.0), None);
        assert_eq!(yaw_from_quaternion(f64::NAN, 0.0, 0.0, 1.0), None);
        // Not normalised: the same yaw.
        let (x, y, z, w) = quaternion_from_yaw(1.0);
        assert!(
            (yaw_from_quaternion(2.0 * x, 2.0 * y, 2.0 * z, 2.0 * w).unwrap() - 1.0).abs() < 1e-12
        );
    }

    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn positions_beyond_the_bound_or_not_finite_are_out_of_bounds() {
        assert!(position_in_bounds(MAX_POSITION, -MAX_POSITION));
        assert!(position_in_bounds(0.0, 0.0));
        for (x, y) in [
            (1e300, 0.0),
            (0.0, -1e308),
            (MAX_POSITION * (1.0 + 1e-12), 0.0),
            (f64::NAN, 0.0),
            (0.0, f64::INFINITY),
        ] {
            assert!(!position_in_bounds(x, y), "({x}, {y})");
        }
    }

    #[test]
    fn wrap_angle_stays_in_half_open_interval() {
        for k in -20..=20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(((a - w) / (2.0 * PI)).round() * 2.0 * PI - (a - w) < 1e-9);
        }
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn transform_round_trip_and_matches_nalgebra() {
        let pose = Pose2::new(1.5, -2.0, 0.8);
        let p = Point2::new(0.3, 4.0);
        let world = pose.transform_point(p);
        let iso = pose.to_isometry() * p;
        assert!((world - iso).norm() < 1e-12);
        let back = pose.inverse_transform_point(world);
        assert!((back - p).norm() < 1e-12);
        let composed = pose.compose(pose.inverse());
        assert!(composed.x.abs() < 1e-12 && composed.y.abs() < 1e-12 && composed.yaw.abs() < 1e-12);
    }
}
