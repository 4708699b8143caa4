//! Pinhole camera with its pose in the robot frame.

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

/// Pinhole intrinsics of a rectified image (no distortion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// The camera matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// The same camera for an image scaled to `width × height` (same lens, resized image).
    pub fn scaled_to(&self, width: u32, height: u32) -> Intrinsics {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Intrinsics {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
        }
    }

    /// Horizontal field of view, radians.
    pub fn horizontal_fov(&self) -> f64 {
        2.0 * (self.width as f64 / (2.0 * self.fx)).atan()
    }

    /// Whether pixel (u, v) lies on the image.
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64
    }
}

/// A calibrated camera mounted on the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera position in the robot frame (z is the height above the ground), metres.
    pub position: Vector3<f64>,
    /// Orientation of the camera link (x forward, y left, z up) in the robot frame.
    pub rotation: Rotation3<f64>,
}

/// Optical frame (z forward, x right, y down) from camera link frame (x forward, y left, z up).
fn link_to_optical() -> Matrix3<f64> {
    Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0)
}

impl CameraModel {
    /// A camera at `position` (robot frame, metres) with roll, pitch, yaw in
    /// radians (ROS fixed-axis RPY; positive pitch looks down).
    pub fn new(
        intrinsics: Intrinsics,
        position: Vector3<f64>,
        roll: f64,
        pitch: f64,
        yaw: f64,
    ) -> Self {
        Self {
            intrinsics,
            position,
            rotation: Rotation3::from_euler_angles(roll, pitch, yaw),
        }
    }

    /// The rotation and translation taking robot-frame points into the optical frame.
    pub fn robot_to_optical(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let r = link_to_optical() * self.rotation.matrix().transpose();
        let t = -(r * self.position);
        (r, t)
    }

    /// Pixel of robot-frame point `p` and its depth along the optical axis;
    /// `None` when it is not in front of the camera. The pixel may lie off the image.
    pub fn project(&self, p: Point3<f64>) -> Option<((f64, f64), f64)> {
        let (r, t) = self.robot_to_optical();
        let c = r * p.coords + t;
        if c.z <= 1e-9 {
            return None;
        }
        let k = &self.intrinsics;
        Some(((k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy), c.z))
    }

    /// The ray through pixel (u, v): origin (the camera centre) and unit
    /// direction, both in the robot frame.
    pub fn pixel_ray(&self, u: f64, v: f64) -> (Point3<f64>, Vector3<f64>) {
        let k = &self.intrinsics;
        let d_opt = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        let (r, _) = self.robot_to_optical();
        let d = (r.transpose() * d_opt).normalize();
        (Point3::from(self.position), d)
    }

    /// Where the ray through pixel (u, v) meets the ground (z = 0), robot frame;
    /// `None` at or above the horizon.
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let (o, d) = self.pixel_ray(u, v);
        if d.z >= -1e-9 {
            return None;
        }
        let s = -o.z / d.z;
        Some((o.x + s * d.x, o.y + s * d.y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraModel {
        CameraModel::new(
            Intrinsics {
                width: 640,
                height: 480,
                fx: 500.0,
                fy: 500.0,
                cx: 320.0,
                cy: 240.0,
            },
            Vector3::new(0.1, 0.0, 0.5),
            0.0,
            15f64.to_radians(),
            0.0,
        )
    }

    #[test]
    fn optical_axis_point_lands_on_principal_point() {
        let c = camera();
        // A point straight along the optical axis: from the camera, forward and 15° down.
        let (s, co) = 15f64.to_radians().sin_cos();
        let p = Point3::new(0.1 + 2.0 * co, 0.0, 0.5 - 2.0 * s);
        let ((u, v), depth) = c.project(p).unwrap();
        assert!((u - 320.0).abs() < 1e-9 && (v - 240.0).abs() < 1e-9);
        assert!((depth - 2.0).abs() < 1e-9);
        // Left of the robot is left in the image; behind the camera is not projected.
        let ((u_left, _), _) = c.project(Point3::new(3.0, 1.0, 0.0)).unwrap();
        assert!(u_left < 320.0);
        assert!(c.project(Point3::new(-1.0, 0.0, 0.0)).is_none());
    }

    #[test]
    fn pixel_ray_inverts_projection() {
        let c = camera();
        let p = Point3::new(4.0, -1.2, 0.0);
        let ((u, v), _) = c.project(p).unwrap();
        let (x, y) = c.pixel_to_ground(u, v).unwrap();
        assert!((x - 4.0).abs() < 1e-9 && (y + 1.2).abs() < 1e-9);
        // The top row of a camera pitched 15° with a 51° vertical FOV sees sky.
        assert!(c.pixel_to_ground(320.0, 0.0).is_none());
    }

    #[test]
    fn scaling_keeps_the_field_of_view() {
        let k = camera().intrinsics;
        let half = k.scaled_to(320, 240);
        assert!((half.horizontal_fov() - k.horizontal_fov()).abs() < 1e-12);
        assert_eq!((half.cx, half.cy), (160.0, 120.0));
    }
}
