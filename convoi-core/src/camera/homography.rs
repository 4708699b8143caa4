//! The ground-plane homography T^RGB_O: robot-frame ground points (x, y, 0) ↔ pixels.

use super::CameraModel;
use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// A homography that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HomographyError {
    /// Not invertible (or numerically close to it).
    #[error("the homography is singular (det = {det:e}): it must be invertible")]
    Singular {
        /// Its determinant, relative to the cube of its norm.
        det: f64,
    },
    /// The ground ahead of the robot does not map in front of the camera.
    #[error("the ground 2 m ahead of the robot maps behind the camera (w = {w:.3} ≤ 0)")]
    GroundBehind {
        /// The homogeneous scale of (2, 0, 1).
        w: f64,
    },
    /// A coefficient is NaN or infinite.
    #[error("the homography has a coefficient that is not finite")]
    NotFinite,
    /// The image is not a resized copy of the calibrated one.
    #[error(
        "the image is {image:?} pixels but the camera is calibrated for {calibrated:?}: \
         a different aspect ratio needs its own calibration"
    )]
    AspectRatio {
        /// Width and height of the image.
        image: (u32, u32),
        /// Width and height the homography was calibrated for.
        calibrated: (u32, u32),
    },
}

/// Ground plane (robot frame, metres) ↔ image (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundHomography {
    h: Matrix3<f64>,
    h_inv: Matrix3<f64>,
}

impl GroundHomography {
    /// From the camera model: `H = K · [r1 r2 t]` of the robot→optical transform.
    pub fn from_camera(camera: &CameraModel) -> Result<Self, HomographyError> {
        let (r, t) = camera.robot_to_optical();
        let a = Matrix3::from_columns(&[r.column(0).into_owned(), r.column(1).into_owned(), t]);
        Self::from_matrix(camera.intrinsics.k() * a)
    }

    /// From an explicit matrix mapping `(x, y, 1)` in metres to `(u·w, v·w, w)`,
    /// with `w > 0` in front of the camera (a hand calibration). Validated:
    /// finite, invertible, and the ground ahead of the robot in front of the camera.
    pub fn from_matrix(h: Matrix3<f64>) -> Result<Self, HomographyError> {
        if h.iter().any(|v| !v.is_finite()) {
            return Err(HomographyError::NotFinite);
        }
        let norm = h.norm();
        let det = h.determinant() / (norm * norm * norm).max(f64::MIN_POSITIVE);
        if det.is_nan() || det.abs() <= 1e-12 {
            return Err(HomographyError::Singular { det });
        }
        let h_inv = h.try_inverse().ok_or(HomographyError::Singular { det })?;
        let w = (h * Vector3::new(2.0, 0.0, 1.0)).z;
        if w <= 0.0 {
            return Err(HomographyError::GroundBehind { w });
        }
        Ok(Self { h, h_inv })
    }

    /// The same homography for the image resized by `sx` across and `sy` down.
    pub fn scaled(&self, sx: f64, sy: f64) -> Result<Self, HomographyError> {
        Self::from_matrix(Matrix3::new(sx, 0.0, 0.0, 0.0, sy, 0.0, 0.0, 0.0, 1.0) * self.h)
    }

    /// The homography for an image of size `image`, when this one was
    /// calibrated at `calibrated`: itself for the same size, scaled for a
    /// resized copy (same aspect ratio within 1 %), an error otherwise.
    pub fn for_image_size(
        &self,
        calibrated: (u32, u32),
        image: (u32, u32),
    ) -> Result<Self, HomographyError> {
        if image == calibrated {
            return Ok(*self);
        }
        let sx = image.0 as f64 / calibrated.0.max(1) as f64;
        let sy = image.1 as f64 / calibrated.1.max(1) as f64;
        if (sx - sy).abs() > 0.01 * sx {
            return Err(HomographyError::AspectRatio { image, calibrated });
        }
        self.scaled(sx, sy)
    }

    /// The matrix T^RGB_O.
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.h
    }

    /// Pixel of ground point (x, y) in the robot frame; `None` behind the camera.
    pub fn to_pixel(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let p = self.h * Vector3::new(x, y, 1.0);
        (p.z > 1e-12).then(|| (p.x / p.z, p.y / p.z))
    }

    /// Ground point (robot frame) seen at pixel (u, v); `None` at or above the horizon.
    pub fn to_ground(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let q = self.h_inv * Vector3::new(u, v, 1.0);
        if q.z.abs() < 1e-12 {
            return None;
        }
        let g = (q.x / q.z, q.y / q.z);
        // Pixels above the horizon back-project behind the camera.
        self.to_pixel(g.0, g.1).map(|_| g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;

    #[test]
    fn explicit_matrices_are_validated() {
        assert!(matches!(
            GroundHomography::from_matrix(Matrix3::zeros()),
            Err(HomographyError::Singular { .. })
        ));
        assert!(matches!(
            GroundHomography::from_matrix(-Matrix3::identity()),
            Err(HomographyError::GroundBehind { .. })
        ));
        let mut m = Matrix3::identity();
        m[(0, 1)] = f64::NAN;
        assert_eq!(
            GroundHomography::from_matrix(m),
            Err(HomographyError::NotFinite)
        );
        let cam = CameraModel::new(
            Intrinsics {
                width: 640,
                height: 480,
                fx: 500.0,
                fy: 500.0,
                cx: 320.0,
                cy: 240.0,
            },
            Vector3::new(0.0, 0.0, 0.6),
            0.0,
            0.3,
            0.0,
        );
        let h = GroundHomography::from_camera(&cam).unwrap();
        // The same matrix, given explicitly (scaled: homographies are up to scale), agrees.
        let explicit = GroundHomography::from_matrix(h.matrix() * 3.0).unwrap();
        // A half-size image gets half the pixel coordinates; another aspect ratio is refused.
        let half = h.for_image_size((640, 480), (320, 240)).unwrap();
        let (p, q) = (
            h.to_pixel(3.0, 0.5).unwrap(),
            half.to_pixel(3.0, 0.5).unwrap(),
        );
        assert!((p.0 / 2.0 - q.0).abs() < 1e-9 && (p.1 / 2.0 - q.1).abs() < 1e-9);
        assert_eq!(h.for_image_size((640, 480), (640, 480)), Ok(h));
        assert!(matches!(
            h.for_image_size((640, 480), (300, 300)),
            Err(HomographyError::AspectRatio { .. })
        ));
        let (a, b) = (
            h.to_pixel(3.0, 0.5).unwrap(),
            explicit.to_pixel(3.0, 0.5).unwrap(),
        );
        assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
    }
}
