//! The simulator's camera at a reduced resolution: rendering at a fraction
//! of the configured size is much faster, and the pipeline sees the same
//! scene through the same lens.

use convoi_core::config::PlatformConfig;

/// Scales the configured camera to `scale` of its resolution (same lens).
pub fn scale_camera(platform: &mut PlatformConfig, scale: f64) {
    if !(scale > 0.0 && scale < 1.0) {
        return;
    }
    let c = &mut platform.camera;
    let (w, h) = (
        (c.width as f64 * scale).round() as u32,
        (c.height as f64 * scale).round() as u32,
    );
    let (sx, sy) = (w as f64 / c.width as f64, h as f64 / c.height as f64);
    c.width = w;
    c.height = h;
    c.fx *= sx;
    c.fy *= sy;
    c.cx *= sx;
    c.cy *= sy;
    let patch = &mut platform.reference.patch_size;
    *patch = ((*patch as f64 * scale).round() as u32).max(8);
    if let Some(m) = c.homography.as_mut() {
        for (row, s) in m.iter_mut().zip([sx, sy, 1.0]) {
            for v in row.iter_mut() {
                *v *= s;
            }
        }
    }
}
