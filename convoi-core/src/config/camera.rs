//! `[camera]`: the camera's intrinsics and its pose on the robot, or a
//! hand-calibrated ground homography.

use serde::{Deserialize, Serialize};

use super::validate::{Checker, End::*};
use crate::camera::{CameraModel, GroundHomography, HomographyError, Intrinsics};
use nalgebra::{Matrix3, Vector3};

/// `[camera]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraSection {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along u, pixels (K[0]).
    pub fx: f64,
    /// Focal length along v, pixels (K[4]).
    pub fy: f64,
    /// Principal point u, pixels (K[2]).
    pub cx: f64,
    /// Principal point v, pixels (K[5]).
    pub cy: f64,
    /// Distortion coefficients (CameraInfo D, plumb_bob k1 k2 p1 p2 k3). Marking
    /// needs a rectified image, so all must be zero.
    pub distortion: Vec<f64>,
    /// Camera position ahead of the robot centre, metres.
    pub x: f64,
    /// Camera position left of the robot centre, metres.
    pub y: f64,
    /// Camera height above the ground, metres.
    pub z: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
    /// Pitch, degrees; positive looks down.
    pub pitch_deg: f64,
    /// Yaw, degrees; positive looks left.
    pub yaw_deg: f64,
    /// A hand-calibrated homography `[[h11, h12, h13], [h21, …], [h31, …]]`
    /// mapping robot-frame ground points (x, y, 1) in metres to pixels. When set,
    /// marking uses it instead of the pinhole model.
    pub homography: Option<[[f64; 3]; 3]>,
}

impl Default for CameraSection {
    /// A ZED 2i left camera at 1280 × 720 (about 90° horizontal field of view),
    /// 0.5 m up, pitched 10° down.
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            fx: 640.0,
            fy: 640.0,
            cx: 640.0,
            cy: 360.0,
            distortion: Vec::new(),
            x: 0.0,
            y: 0.0,
            z: 0.5,
            roll_deg: 0.0,
            pitch_deg: 10.0,
            yaw_deg: 0.0,
            homography: None,
        }
    }
}

impl CameraSection {
    /// The intrinsics.
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }

    /// The pinhole model.
    pub fn model(&self) -> CameraModel {
        CameraModel::new(
            self.intrinsics(),
            Vector3::new(self.x, self.y, self.z),
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        )
    }

    /// T^RGB_O: the explicit homography if given, else the pinhole model's.
    pub fn homography(&self) -> Result<GroundHomography, HomographyError> {
        match self.homography {
            Some(m) => GroundHomography::from_matrix(Matrix3::from_fn(|r, c| m[r][c])),
            None => GroundHomography::from_camera(&self.model()),
        }
    }
}

/// The problems of `[camera]`.
pub(crate) fn check_camera(c: &CameraSection, k: &mut Checker) {
    k.count("camera.width", c.width as usize, 16, 16384);
    k.count("camera.height", c.height as usize, 16, 16384);
    k.range("camera.fx", c.fx, Excl(0.0), Incl(1e6));
    k.range("camera.fy", c.fy, Excl(0.0), Incl(1e6));
    k.range("camera.cx", c.cx, Incl(0.0), Incl(c.width as f64));
    k.range("camera.cy", c.cy, Incl(0.0), Incl(c.height as f64));
    if !matches!(c.distortion.len(), 0 | 4 | 5 | 8 | 12 | 14) {
        k.problem(
            "camera.distortion",
            format!(
                "has {} coefficients: expected 0, 4, 5, 8, 12 or 14 (OpenCV / CameraInfo D)",
                c.distortion.len()
            ),
        );
    } else if c.distortion.iter().any(|&d| d != 0.0) {
        k.problem(
            "camera.distortion",
            format!(
                "{:?}: lens distortion is not supported; feed rectified images \
                 (image_rect from image_proc) with their rectified intrinsics and zero distortion",
                c.distortion
            ),
        );
    }
    k.range("camera.x", c.x, Incl(-5.0), Incl(5.0));
    k.range("camera.y", c.y, Incl(-5.0), Incl(5.0));
    k.range("camera.z", c.z, Excl(0.0), Incl(10.0));
    k.range("camera.roll_deg", c.roll_deg, Incl(-180.0), Incl(180.0));
    k.range("camera.pitch_deg", c.pitch_deg, Excl(-90.0), Excl(90.0));
    k.range("camera.yaw_deg", c.yaw_deg, Incl(-180.0), Incl(180.0));
    if k.problems.iter().any(|p| p.key.starts_with("camera.")) {
        return;
    }
    if let Err(e) = c.homography() {
        let key = if c.homography.is_some() {
            "camera.homography"
        } else {
            "camera.pitch_deg"
        };
        k.problem(key, e.to_string());
    } else if c.homography.is_none()
        && c.model()
            .pixel_to_ground(c.cx, c.height as f64 - 1.0)
            .is_none()
    {
        // The lowest image row must see the ground, or no marker can ever be drawn.
        k.problem(
            "camera.pitch_deg",
            format!(
                "{}: the camera sees no ground (its lowest row is above the horizon)",
                c.pitch_deg
            ),
        );
    }
}
