//! Unicycle rollouts at constant (v, ω), integrated exactly (circular arcs).
//!
//! For constant velocities the position after time t is `v · g(ω, t)` with
//! `g(ω, t) = (sin ωt / ω, (1 − cos ωt) / ω)`, so one table of `g` per ω sample
//! serves every v sample: the rollout of (v, ω) is the ω row scaled by v.

/// Pose at time `t` after starting at the origin with constant (v, ω):
/// `(x, y, heading)`. Closed form, used as the reference for the table.
pub fn pose_at(v: f64, w: f64, t: f64) -> (f64, f64, f64) {
    let th = w * t;
    if w.abs() < 1e-6 {
        // Series of the arc: avoids 1 − cos θ cancelling to 0.
        (v * t * (1.0 - th * th / 6.0), 0.5 * v * t * th, th)
    } else {
        (v * th.sin() / w, v * (1.0 - th.cos()) / w, th)
    }
}

/// Unit-speed arc points for each angular velocity sample, at `substeps`
/// points per Δt so that collision checks are never coarser than the grid.
#[derive(Debug, Clone)]
pub struct ArcTable {
    steps: usize,
    substeps: usize,
    dt: f64,
    points: Vec<(f64, f64)>,
    reach: Vec<f64>,
}

impl ArcTable {
    /// Storage for `angular_samples` rows of `steps × substeps` points, spaced `dt / substeps`.
    pub fn new(angular_samples: usize, steps: usize, substeps: usize, dt: f64) -> Self {
        let substeps = substeps.max(1);
        let steps = steps * substeps;
        Self {
            steps,
            substeps,
            dt: dt / substeps as f64,
            points: vec![(0.0, 0.0); angular_samples * steps],
            reach: vec![0.0; angular_samples],
        }
    }

    /// Points per rollout (steps × substeps).
    pub fn len(&self) -> usize {
        self.steps
    }

    /// Whether rows are empty (never: at least one point).
    pub fn is_empty(&self) -> bool {
        self.steps == 0
    }

    /// Points per Δt.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Refills the table for the angular velocities `ws` (at most the capacity).
    pub fn fill(&mut self, ws: &[f64]) {
        let steps = self.steps;
        for ((row, &w), reach) in self
            .points
            .chunks_exact_mut(steps)
            .zip(ws)
            .zip(&mut self.reach)
        {
            let a = w * self.dt;
            let (sa, ca) = a.sin_cos();
            // Displacement of one step at unit speed, in the heading frame of the step start.
            let (dx, dy) = if w.abs() < 1e-6 {
                (self.dt * (1.0 - a * a / 6.0), 0.5 * a * self.dt)
            } else {
                (sa / w, (1.0 - ca) / w)
            };
            let (mut c, mut s) = (1.0f64, 0.0f64);
            let (mut x, mut y) = (0.0f64, 0.0f64);
            *reach = 0.0;
            for p in row.iter_mut() {
                x += c * dx - s * dy;
                y += s * dx + c * dy;
                *p = (x, y);
                *reach = reach.max(x.abs()).max(y.abs());
                let c2 = c * ca - s * sa;
                s = s * ca + c * sa;
                c = c2;
            }
        }
    }

    /// The largest |x| or |y| of row `j`'s unit-speed points: the rollout of
    /// (v, ω_j) stays within `|v| · reach` of the robot on both axes.
    #[inline]
    pub fn reach(&self, j: usize) -> f64 {
        self.reach[j]
    }

    /// The unit-speed points (times Δt/substeps, …, t_hor) of angular sample `j`.
    #[inline]
    pub fn row(&self, j: usize) -> &[(f64, f64)] {
        &self.points[j * self.steps..(j + 1) * self.steps]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_closed_form() {
        let ws = [-1.0, -0.3, 0.0, 1e-8, 0.5, 1.2];
        let mut t = ArcTable::new(ws.len(), 30, 2, 0.1);
        t.fill(&ws);
        assert_eq!(t.len(), 60);
        for (j, &w) in ws.iter().enumerate() {
            for (k, &(gx, gy)) in t.row(j).iter().enumerate() {
                let time = 0.05 * (k + 1) as f64;
                let (x, y, _) = pose_at(0.7, w, time);
                assert!(
                    (0.7 * gx - x).abs() < 1e-9 && (0.7 * gy - y).abs() < 1e-9,
                    "w={w} k={k}"
                );
            }
        }
    }

    #[test]
    fn turning_left_goes_left() {
        let (x, y, th) = pose_at(0.3, 0.5, 2.0);
        assert!(x > 0.0 && y > 0.0 && th > 0.0);
    }
}
