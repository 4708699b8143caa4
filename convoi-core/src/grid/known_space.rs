//! What the scan says is free, beam by beam. Along a beam with a return the
//! space is free out to the hit (less the inflation radius); along a beam
//! with no return (+inf, or at or beyond `range_max`: REP 117) it is free out
//! to `range_max`. A beam without information (NaN, below `range_min`) says
//! nothing, nor does a direction the scan has no beam for (a short `ranges`
//! array, or outside the scanner's field of view): that space is unknown, not
//! free. The grid holds only obstacles, so this is what tells "nothing there"
//! from "nothing known", inside the grid and beyond its edge.

use crate::frames::Pose2;
use crate::scan::{LaserScan, Reading, classify};
use std::f64::consts::TAU;

/// The free distance along each beam of the latest scan, in the lidar frame.
#[derive(Debug, Clone, Default)]
pub struct BeamFreeSpace {
    /// Whether the map was built from a scan (`false`: from points, no beam information).
    from_scan: bool,
    lidar: Pose2,
    angle_min: f64,
    increment: f64,
    /// Beams in a full turn (2π / |increment|).
    beams_per_turn: f64,
    /// Whether the beams close the circle (the last one neighbours the first).
    full_circle: bool,
    free: Vec<f32>,
}

impl BeamFreeSpace {
    /// Refills the table from `scan` (which passed [`LaserScan::validate`])
    /// taken by a lidar at `lidar` in the robot frame. Keeps its storage.
    pub(crate) fn fill(&mut self, scan: &LaserScan, lidar: Pose2, inflation_radius: f64) {
        self.from_scan = true;
        self.lidar = lidar;
        self.angle_min = scan.angle_min as f64;
        self.increment = scan.angle_increment as f64;
        self.beams_per_turn = TAU / self.increment.abs();
        self.full_circle = scan.ranges.len() as f64 >= self.beams_per_turn - 1.5;
        let margin = inflation_radius.max(0.0) as f32;
        self.free.clear();
        self.free.extend(scan.ranges.iter().map(|&r| {
            match classify(r, scan.range_min, scan.range_max) {
                Reading::Hit(r) => (r - margin).max(0.0),
                Reading::NoReturn => scan.range_max,
                Reading::TooClose | Reading::Invalid => 0.0,
            }
        }));
    }

    /// Forgets the scan: the map was built from points and has no beams.
    pub(crate) fn clear(&mut self) {
        self.from_scan = false;
        self.free.clear();
    }

    /// Whether the table describes a scan (a map built from points has none).
    pub fn from_scan(&self) -> bool {
        self.from_scan
    }

    /// Metres known to be free from the lidar along lidar-frame `bearing`:
    /// the smaller of the two beams either side of it, and 0 where the scan
    /// has no beam (outside its field of view, beyond a short `ranges`).
    pub fn free_along(&self, bearing: f64) -> f64 {
        let len = self.free.len();
        if len == 0 || !bearing.is_finite() {
            return 0.0;
        }
        // Fractional beam index, brought into [0, beams_per_turn).
        let k = ((bearing - self.angle_min) / self.increment).rem_euclid(self.beams_per_turn);
        let last = (len - 1) as f64;
        let beam = |i: usize| self.free[i] as f64;
        if k <= last {
            let i0 = k.floor() as usize;
            let i1 = (i0 + 1).min(len - 1);
            return beam(i0).min(beam(i1));
        }
        if self.full_circle {
            // Between the last beam and the first, across the seam.
            return beam(len - 1).min(beam(0));
        }
        // Within half a beam outside either end of the fan still counts.
        if k <= last + 0.5 {
            beam(len - 1)
        } else if k >= self.beams_per_turn - 0.5 {
            beam(0)
        } else {
            0.0
        }
    }

    /// Whether robot-frame point (x, y) lies where the scan saw free space.
    pub fn is_known_free(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.lidar.x, y - self.lidar.y);
        let (s, c) = self.lidar.yaw.sin_cos();
        // Into the lidar frame.
        let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
        let d = lx.hypot(ly);
        d <= 1e-9 || d <= self.free_along(ly.atan2(lx))
    }

    /// Whether the segment from the robot origin to robot-frame (x, y) lies
    /// in free space the scan saw, sampled every `step` metres; the part
    /// within `own_radius` of the robot (its own footprint) is not checked.
    /// A map built from points has no beams and always passes.
    pub fn segment_known_free(&self, x: f64, y: f64, step: f64, own_radius: f64) -> bool {
        self.segment_known_free_between((0.0, 0.0), (x, y), step, own_radius)
    }

    /// [`Self::segment_known_free`] for the segment between two robot-frame
    /// points; the part within `own_radius` of the robot origin is not checked.
    pub fn segment_known_free_between(
        &self,
        from: (f64, f64),
        to: (f64, f64),
        step: f64,
        own_radius: f64,
    ) -> bool {
        if !self.from_scan {
            return true;
        }
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let length = dx.hypot(dy);
        if !length.is_finite() || !from.0.is_finite() || !from.1.is_finite() {
            return false;
        }
        let samples = (length / step.max(1e-3)).ceil().min(1e5) as usize;
        (0..=samples).all(|i| {
            let t = if samples == 0 {
                1.0
            } else {
                i as f64 / samples as f64
            };
            let (x, y) = (from.0 + t * dx, from.1 + t * dy);
            x.hypot(y) <= own_radius || self.is_known_free(x, y)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(angle_min: f32, inc: f32, ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            angle_min,
            angle_max: angle_min + inc * (ranges.len().max(1) - 1) as f32,
            angle_increment: inc,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 8.0,
            ranges,
            intensities: vec![],
        }
    }

    fn table(s: &LaserScan, lidar: Pose2) -> BeamFreeSpace {
        let mut t = BeamFreeSpace::default();
        t.fill(s, lidar, 0.2);
        t
    }

    #[test]
    fn hits_no_returns_and_invalid_beams() {
        // Beams at -0.1, 0, 0.1 rad: a hit at 3 m, +inf, NaN.
        let t = table(
            &scan(-0.1, 0.1, vec![3.0, f32::INFINITY, f32::NAN]),
            Pose2::default(),
        );
        assert!((t.free_along(-0.1) - 2.8).abs() < 1e-6);
        // Between the hit and the no-return beam: the smaller.
        assert!((t.free_along(-0.05) - 2.8).abs() < 1e-6);
        assert!((t.free_along(0.0) - 0.0).abs() < 1e-6, "next to NaN");
        // Beyond the fan (more than half a beam past either end): unknown.
        assert_eq!(t.free_along(0.5), 0.0);
        assert_eq!(t.free_along(-0.5), 0.0);
        assert!((t.free_along(-0.14) - 2.8).abs() < 1e-6);
        assert!(t.is_known_free(2.0, -0.2));
        assert!(!t.is_known_free(3.5, -0.35));
    }

    #[test]
    fn no_return_is_free_to_range_max() {
        let t = table(&scan(-0.1, 0.1, vec![f32::INFINITY; 3]), Pose2::default());
        assert!(t.segment_known_free(7.5, 0.0, 0.05, 0.3));
        assert!(!t.segment_known_free(8.5, 0.0, 0.05, 0.3));
    }

    #[test]
    fn full_circle_wraps_and_negative_increments_work() {
        let n = 360;
        let inc = std::f32::consts::TAU / n as f32;
        let t = table(&scan(0.0, inc, vec![5.0; n]), Pose2::default());
        for a in [-3.1, -1.0, 0.0, 1.0, 3.1, 6.2] {
            assert!((t.free_along(a) - 4.8).abs() < 1e-5, "{a}");
        }
        // Clockwise scanner from +π/2 to -π/2, hit at 2 m only on the right half.
        let inc = -std::f32::consts::PI / 180.0;
        let ranges: Vec<f32> = (0..181).map(|i| if i > 90 { 2.0 } else { 6.0 }).collect();
        let t = table(
            &scan(std::f32::consts::FRAC_PI_2, inc, ranges),
            Pose2::default(),
        );
        assert!((t.free_along(0.5) - 5.8).abs() < 1e-5);
        assert!((t.free_along(-0.5) - 1.8).abs() < 1e-5);
        assert_eq!(t.free_along(std::f64::consts::PI), 0.0, "behind: no beam");
    }

    #[test]
    fn an_offset_lidar_sees_from_its_own_place() {
        // Lidar 1 m ahead of the robot centre, one beam straight ahead hitting at 2 m.
        let lidar = Pose2 {
            x: 1.0,
            y: 0.0,
            yaw: 0.0,
        };
        let t = table(&scan(-0.01, 0.01, vec![2.0, 2.0, 2.0]), lidar);
        assert!(t.is_known_free(2.5, 0.0));
        assert!(!t.is_known_free(3.0, 0.0));
        // The robot's own footprint is not checked; behind the lidar is not seen.
        assert!(t.segment_known_free(2.5, 0.0, 0.05, 1.05));
        assert!(!t.segment_known_free(2.5, 0.0, 0.05, 0.5));
    }

    #[test]
    fn a_map_from_points_has_no_beams() {
        let mut t = table(&scan(0.0, 0.1, vec![1.0]), Pose2::default());
        t.clear();
        assert!(!t.from_scan());
        assert!(t.segment_known_free(100.0, 0.0, 0.05, 0.0));
    }
}
