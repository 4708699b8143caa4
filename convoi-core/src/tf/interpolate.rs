//! Between two samples of a transform, and from 3-D to the plane.

use crate::frames::Pose2;
use nalgebra::{Isometry3, Translation3};

/// The transform a fraction `t` (0 → `a`, 1 → `b`) of the way from `a` to
/// `b`: translation linearly, rotation by spherical interpolation, as tf2.
pub fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, t: f64) -> Isometry3<f64> {
    let translation = a.translation.vector.lerp(&b.translation.vector, t);
    // Opposite quaternions are the same rotation: slerp's shortest way handles them.
    let rotation = a
        .rotation
        .try_slerp(&b.rotation, t, 1e-9)
        .unwrap_or(if t < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

/// The planar pose of a transform: its x, y and the yaw of its rotation
/// (roll and pitch dropped, as a ground robot's planner sees the frame).
pub fn planar(iso: &Isometry3<f64>) -> Pose2 {
    let (_, _, yaw) = iso.rotation.euler_angles();
    Pose2::new(iso.translation.vector.x, iso.translation.vector.y, yaw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn halfway_is_halfway_in_position_and_angle() {
        let a = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.0),
        );
        let b = Isometry3::from_parts(
            Translation3::new(2.0, -4.0, 1.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
        );
        let m = interpolate(&a, &b, 0.5);
        assert!((m.translation.vector - Vector3::new(1.0, -2.0, 0.5)).norm() < 1e-12);
        assert!((planar(&m).yaw - 0.5).abs() < 1e-12);
        // Across ±π the short way round.
        let c = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 3.0),
        );
        let d = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, -3.0),
        );
        let yaw = planar(&interpolate(&c, &d, 0.5)).yaw;
        assert!((yaw.abs() - std::f64::consts::PI).abs() < 1e-9, "{yaw}");
    }

    #[test]
    fn planar_drops_roll_and_pitch() {
        let iso = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
        );
        let p = planar(&iso);
        assert_eq!((p.x, p.y), (1.0, 2.0));
        assert!((p.yaw - 0.7).abs() < 1e-12, "{p:?}");
    }
}
