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

    /// [`Self::fill`] with four rows integrated side by side: the same
    /// operations on each row, so the same points bit for bit, but four
    /// independent recurrences keep the multiplier busy where one waits on
    /// its own previous step (the planner's; `fill` stays for the pre-#25
    /// reference planner).
    pub fn fill_interleaved(&mut self, ws: &[f64]) {
        const K: usize = 4;
        let steps = self.steps;
        let rows = ws.len().min(self.reach.len());
        let groups = rows / K;
        let dt = self.dt;
        for g in 0..groups {
            let mut sa = [0.0; K];
            let mut ca = [0.0; K];
            let mut dx = [0.0; K];
            let mut dy = [0.0; K];
            for q in 0..K {
                let w = ws[g * K + q];
                let a = w * dt;
                (sa[q], ca[q]) = a.sin_cos();
                (dx[q], dy[q]) = if w.abs() < 1e-6 {
                    (dt * (1.0 - a * a / 6.0), 0.5 * a * dt)
                } else {
                    (sa[q] / w, (1.0 - ca[q]) / w)
                };
            }
            let (mut c, mut s) = ([1.0f64; K], [0.0f64; K]);
            let (mut x, mut y) = ([0.0f64; K], [0.0f64; K]);
            let mut reach = [0.0f64; K];
            let block = &mut self.points[g * K * steps..(g + 1) * K * steps];
            for k in 0..steps {
                for q in 0..K {
                    x[q] += c[q] * dx[q] - s[q] * dy[q];
                    y[q] += s[q] * dx[q] + c[q] * dy[q];
                    block[q * steps + k] = (x[q], y[q]);
                    reach[q] = reach[q].max(x[q].abs()).max(y[q].abs());
                    let c2 = c[q] * ca[q] - s[q] * sa[q];
                    s[q] = s[q] * ca[q] + c[q] * sa[q];
                    c[q] = c2;
                }
            }
            self.reach[g * K..(g + 1) * K].copy_from_slice(&reach);
        }
        // The rows left over, one at a time as `fill` does them.
        let rest = groups * K..rows;
        for ((&w, row), r) in ws[rest.clone()]
            .iter()
            .zip(self.points[rest.start * steps..rest.end * steps].chunks_exact_mut(steps))
            .zip(&mut self.reach[rest])
        {
            let a = w * dt;
            let (sa, ca) = a.sin_cos();
            let (dx, dy) = if w.abs() < 1e-6 {
                (dt * (1.0 - a * a / 6.0), 0.5 * a * dt)
            } else {
                (sa / w, (1.0 - ca) / w)
            };
            let (mut c, mut s) = (1.0f64, 0.0f64);
            let (mut x, mut y) = (0.0f64, 0.0f64);
            let mut reach = 0.0f64;
            for p in row {
                x += c * dx - s * dy;
                y += s * dx + c * dy;
                *p = (x, y);
                reach = reach.max(x.abs()).max(y.abs());
                let c2 = c * ca - s * sa;
                s = s * ca + c * sa;
                c = c2;
            }
            *r = reach;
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
    fn interleaved_fill_is_fill_bit_for_bit() {
        let ws: Vec<f64> = (0..11)
            .map(|i| -1.0 + 0.2 * i as f64)
            .chain([1e-8, 0.0])
            .collect();
        for substeps in [1, 3] {
            let mut a = ArcTable::new(ws.len(), 30, substeps, 0.1);
            let mut b = a.clone();
            a.fill(&ws);
            b.fill_interleaved(&ws);
            assert_eq!(a.points, b.points);
            assert_eq!(a.reach, b.reach);
        }
    }

    #[test]
    fn turning_left_goes_left() {
        let (x, y, th) = pose_at(0.3, 0.5, 2.0);
        assert!(x > 0.0 && y > 0.0 && th > 0.0);
    }
}
