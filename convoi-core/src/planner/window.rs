//! The dynamic window: velocities reachable within one control period.

use super::VelocityLimits;

/// The rectangle of reachable (v, ω), already intersected with the base limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicWindow {
    /// Lowest linear velocity, m/s.
    pub v_lo: f64,
    /// Highest linear velocity, m/s.
    pub v_hi: f64,
    /// Lowest angular velocity, rad/s.
    pub w_lo: f64,
    /// Highest angular velocity, rad/s.
    pub w_hi: f64,
}

impl DynamicWindow {
    /// V_s ∩ V_d for current velocity (v, ω): `[v − a_v·T, v + a_v·T] ∩ [v_min, v_max]`
    /// and the same for ω. A current velocity outside the limits (odometry
    /// noise, a push) still yields a non-empty window at the nearest limit.
    pub fn new(v: f64, w: f64, limits: &VelocityLimits, period: f64) -> Self {
        let (v, w) = (finite_or_zero(v), finite_or_zero(w));
        let (v_lo, v_hi) = clamp_range(
            v - limits.a_v * period,
            v + limits.a_v * period,
            limits.v_min,
            limits.v_max,
        );
        let (w_lo, w_hi) = clamp_range(
            w - limits.a_w * period,
            w + limits.a_w * period,
            -limits.w_max,
            limits.w_max,
        );
        Self {
            v_lo,
            v_hi,
            w_lo,
            w_hi,
        }
    }

    /// Whether (v, ω) lies inside the window, with a small tolerance.
    pub fn contains(&self, v: f64, w: f64) -> bool {
        const EPS: f64 = 1e-9;
        v >= self.v_lo - EPS && v <= self.v_hi + EPS && w >= self.w_lo - EPS && w <= self.w_hi + EPS
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

fn clamp_range(lo: f64, hi: f64, min: f64, max: f64) -> (f64, f64) {
    let lo2 = lo.clamp(min, max);
    let hi2 = hi.clamp(min, max);
    (lo2.min(hi2), hi2.max(lo2))
}

/// Fills `out` with `out.len()` samples evenly spread over `[lo, hi]`; when 0
/// lies inside the range the sample nearest to it is moved onto 0 exactly, so
/// that stopping and driving straight are always candidates.
pub fn fill_samples(lo: f64, hi: f64, out: &mut [f64]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    if n == 1 {
        out[0] = if lo <= 0.0 && hi >= 0.0 {
            0.0
        } else {
            0.5 * (lo + hi)
        };
        return;
    }
    let step = (hi - lo) / (n - 1) as f64;
    let mut nearest = 0;
    for (i, o) in out.iter_mut().enumerate() {
        *o = lo + step * i as f64;
    }
    out[n - 1] = hi;
    if lo <= 0.0 && hi >= 0.0 {
        for i in 1..n {
            if out[i].abs() < out[nearest].abs() {
                nearest = i;
            }
        }
        out[nearest] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> VelocityLimits {
        VelocityLimits {
            v_min: 0.0,
            v_max: 0.3,
            w_max: 1.0,
            a_v: 0.5,
            a_w: 2.0,
        }
    }

    #[test]
    fn window_is_reachable_set_within_limits() {
        let w = DynamicWindow::new(0.1, 0.0, &limits(), 0.1);
        assert!((w.v_lo - 0.05).abs() < 1e-12 && (w.v_hi - 0.15).abs() < 1e-12);
        assert!((w.w_lo + 0.2).abs() < 1e-12 && (w.w_hi - 0.2).abs() < 1e-12);
        let w = DynamicWindow::new(0.0, 0.95, &limits(), 0.1);
        assert_eq!(w.v_lo, 0.0);
        assert_eq!(w.w_hi, 1.0);
        // Faster than allowed: the window collapses onto the limit instead of being empty.
        let w = DynamicWindow::new(2.0, 0.0, &limits(), 0.1);
        assert_eq!((w.v_lo, w.v_hi), (0.3, 0.3));
        let w = DynamicWindow::new(f64::NAN, f64::INFINITY, &limits(), 0.1);
        assert!(w.contains(0.0, 0.0));
    }

    #[test]
    fn samples_cover_range_and_include_zero() {
        let mut s = [0.0; 40];
        fill_samples(-0.2, 0.2, &mut s);
        assert_eq!(s[0], -0.2);
        assert_eq!(s[39], 0.2);
        assert!(s.contains(&0.0));
        let mut s = [0.0; 5];
        fill_samples(0.1, 0.3, &mut s);
        assert!(!s.contains(&0.0));
        assert!((s[2] - 0.2).abs() < 1e-12);
    }
}
