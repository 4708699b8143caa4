//! The cost terms of Q1 and Q2 and their normalisation over V_r.

use crate::frames::wrap_angle;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// head(v, ω): the angle between the heading at the end of the rollout and
/// the direction from there to `goal`, in [0, π] (Fox et al.'s heading term,
/// as a cost). The planner passes the goal under Q1 and the reference path's
/// pursuit point ([`carrot`]) under Q2.
#[inline]
pub fn heading(goal: (f64, f64), end: (f64, f64, f64)) -> f64 {
    let dir = atan2_approx(goal.1 - end.1, goal.0 - end.0);
    let mut d = dir - end.2;
    // Cheap wrap for the usual |d| < 3π; the general one otherwise.
    if d.abs() > 3.0 * PI {
        d = wrap_angle(d);
    }
    if d > PI {
        d -= TAU;
    } else if d < -PI {
        d += TAU;
    }
    d.abs().min(PI)
}

/// atan2 to within 2e-6 rad (octant reduction and a degree-11 minimax
/// polynomial), about five times faster than libm's; enough for a cost term
/// evaluated 800 times per planning step.
#[inline]
pub fn atan2_approx(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 || !hi.is_finite() {
        return y.atan2(x);
    }
    let a = lo / hi;
    let s = a * a;
    let mut r = a
        * (0.999_977_26
            + s * (-0.332_623_47
                + s * (0.193_543_46
                    + s * (-0.116_432_87 + s * (0.052_653_32 - s * 0.011_721_20)))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

/// obs(v, ω): how much the smallest clearance along the rollout falls short of
/// `cap` metres; 0 for trajectories that stay `cap` or more from every obstacle.
#[inline]
pub fn obstacle(min_clearance: f64, cap: f64) -> f64 {
    cap - min_clearance.min(cap)
}

/// vel(v, ω): how much slower than `v_max` the sample is.
#[inline]
pub fn velocity(v: f64, v_max: f64) -> f64 {
    v_max - v
}

/// ref(v, ω) = |y_ref,i − y_{t+t_hor}| (eq. 6).
#[inline]
pub fn reference(target_y: f64, end_y: f64) -> f64 {
    (target_y - end_y).abs()
}

/// ref(v, ω) measured across the path: the distance from the rollout's end to
/// the line through the reference point `target` along the path's `direction`.
/// For a path running along the robot's heading this is exactly eq. 6,
/// |y_ref,i − y_{t+t_hor}|; for a bending path it does not reward stopping
/// short of a point the robot is about to pass.
#[inline]
pub fn cross_track(target: (f64, f64), direction: f64, end: (f64, f64, f64)) -> f64 {
    let (s, c) = direction.sin_cos();
    ((end.0 - target.0) * s - (end.1 - target.1) * c).abs()
}

/// [`cross_track`] with `direction.sin_cos()` computed once by the caller:
/// the same value bit for bit, for the planner's per-sample loop.
#[inline]
pub fn cross_track_sin_cos(target: (f64, f64), (s, c): (f64, f64), end: (f64, f64, f64)) -> f64 {
    ((end.0 - target.0) * s - (end.1 - target.1) * c).abs()
}

/// The reference point eq. 6 follows: among robot-frame points with x > 0, the
/// one with the smallest x. `None` when no point lies ahead.
pub fn reference_target(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    reference_target_index(points).map(|i| points[i])
}

/// The index of [`reference_target`] in `points`.
pub fn reference_target_index(points: &[(f64, f64)]) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.0 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
        .map(|(i, _)| i)
}

/// The direction (radians, robot frame) the reference path runs in at point
/// `i`: toward the next point, or from the previous one at the end, or from
/// the robot for a single point.
pub fn path_direction(points: &[(f64, f64)], i: usize) -> f64 {
    let p = points[i];
    let (from, to) = match (i.checked_sub(1).map(|j| points[j]), points.get(i + 1)) {
        (_, Some(&next)) if (next.0 - p.0).hypot(next.1 - p.1) > 1e-6 => (p, next),
        (Some(prev), _) if (p.0 - prev.0).hypot(p.1 - prev.1) > 1e-6 => (prev, p),
        _ => ((0.0, 0.0), p),
    };
    (to.1 - from.1).atan2(to.0 - from.0)
}

/// The pursuit point of a reference path: the robot's foot point on the
/// path's line (through `target` along `direction`), moved `lookahead` metres
/// along it. Steering toward it turns the robot onto the path at an angle that
/// shrinks as it gets there, and it never lies inside the rollouts' reach.
pub fn carrot(target: (f64, f64), direction: f64, lookahead: f64) -> (f64, f64) {
    let (s, c) = direction.sin_cos();
    let along = -(target.0 * c + target.1 * s); // foot point: target + along · d
    let t = along + lookahead;
    (target.0 + t * c, target.1 + t * s)
}

/// Running sum of one cost term, for normalising each sample's share of it
/// over V_r (Fox et al.'s "normalised to [0, 1]", as DWA implementations
/// commonly do it: a term whose values barely differ across the window
/// contributes barely different shares, instead of being stretched to [0, 1]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Total {
    sum: f64,
}

impl Total {
    /// Includes `x` (≥ 0).
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.sum += x;
    }

    /// `x`'s share of the total; 0 when the total is 0.
    #[inline]
    pub fn share(&self, x: f64) -> f64 {
        if self.sum > 1e-12 { x / self.sum } else { 0.0 }
    }
}

/// Running minimum and maximum, for min–max normalisation: the planner uses it
/// for σ, on the weighted sum Q1 (the terms themselves are normalised by [`Total`]).
#[derive(Debug, Clone, Copy)]
pub struct Range {
    lo: f64,
    hi: f64,
}

impl Default for Range {
    fn default() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
}

impl Range {
    /// Includes `x`.
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.lo = self.lo.min(x);
        self.hi = self.hi.max(x);
    }

    /// Maps `x` into [0, 1] over the range seen; 0 when the range is a single value
    /// (a term that does not tell samples apart contributes nothing).
    #[inline]
    pub fn normalise(&self, x: f64) -> f64 {
        let span = self.hi - self.lo;
        if span > 1e-12 {
            (x - self.lo) / span
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_is_zero_when_pointing_at_goal() {
        assert!(heading((5.0, 0.0), (1.0, 0.0, 0.0)).abs() < 1e-12);
        assert!((heading((5.0, 0.0), (1.0, 0.0, PI)) - PI).abs() < 1e-12);
        assert!((heading((1.0, 1.0), (1.0, 0.0, 0.0)) - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn atan2_approx_is_within_1e5_of_libm() {
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            let a = -PI + TAU * i as f64 / 2000.0;
            for r in [1e-6, 0.3, 1.0, 17.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((atan2_approx(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 1e-5, "worst error {worst}");
        assert_eq!(atan2_approx(0.0, 0.0), 0.0f64.atan2(0.0));
        assert!(atan2_approx(f64::NAN, 1.0).is_nan());
    }

    #[test]
    fn reference_target_is_nearest_point_ahead() {
        let pts = [(-1.0, 3.0), (2.5, 1.0), (0.4, -0.5), (5.0, 2.0)];
        assert_eq!(reference_target(&pts), Some((0.4, -0.5)));
        assert_eq!(reference_target(&[(-1.0, 0.0), (0.0, 1.0)]), None);
        assert_eq!(
            reference_target(&[(f64::NAN, 0.0), (1.0, 2.0)]),
            Some((1.0, 2.0))
        );
    }

    #[test]
    fn carrot_lies_ahead_on_the_path_line() {
        // Path along y = 1 (direction 0): the foot point is (0, 1), the carrot 2 m on.
        let c = carrot((3.0, 1.0), 0.0, 2.0);
        assert!((c.0 - 2.0).abs() < 1e-12 && (c.1 - 1.0).abs() < 1e-12);
        let c = carrot((1.0, 1.0), FRAC_PI_2, 1.0);
        assert!((c.0 - 1.0).abs() < 1e-12 && (c.1 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cross_track_is_eq6_for_a_straight_path() {
        let end = (0.9, 0.2, 0.1);
        assert!((cross_track((2.5, 1.0), 0.0, end) - reference(1.0, 0.2)).abs() < 1e-12);
        // A path running along +y: the distance across it is in x.
        assert!((cross_track((2.0, 0.0), FRAC_PI_2, end) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn normalisation_maps_to_unit_interval() {
        let mut r = Range::default();
        for x in [3.0, 1.0, 2.0] {
            r.add(x);
        }
        assert_eq!(r.normalise(1.0), 0.0);
        assert_eq!(r.normalise(3.0), 1.0);
        assert_eq!(r.normalise(2.0), 0.5);
        let mut flat = Range::default();
        flat.add(4.0);
        assert_eq!(flat.normalise(4.0), 0.0);
        assert_eq!(obstacle(2.0, 1.0), 0.0);
        assert_eq!(obstacle(0.25, 1.0), 0.75);
    }
}
