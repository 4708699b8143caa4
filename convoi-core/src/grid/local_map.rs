//! The occupancy grid with its inflation and distance field, as one value the
//! planner and marking read.

use super::GridGeometry;
use super::known_space::BeamFreeSpace;

/// O_t: raw obstacle cells from the latest scan, the same cells inflated by the
/// robot's radius, and the Euclidean distance (metres) from every cell centre
/// to the nearest raw obstacle cell centre.
#[derive(Debug, Clone)]
pub struct LocalMap {
    pub(crate) geometry: GridGeometry,
    pub(crate) inflation_radius: f64,
    pub(crate) occupied: Vec<u8>,
    pub(crate) inflated: Vec<u8>,
    pub(crate) distance: Vec<f32>,
    pub(crate) beams: BeamFreeSpace,
}

impl LocalMap {
    /// An empty map (no obstacles) with storage for `geometry`.
    pub fn new(geometry: GridGeometry, inflation_radius: f64) -> Self {
        let len = geometry.len();
        Self {
            geometry,
            inflation_radius,
            occupied: vec![0; len],
            inflated: vec![0; len],
            distance: vec![f32::INFINITY; len],
            beams: BeamFreeSpace::default(),
        }
    }

    /// The grid's geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The radius obstacles are inflated by, metres.
    pub fn inflation_radius(&self) -> f64 {
        self.inflation_radius
    }

    /// Raw obstacle cells (1 = obstacle), row-major `iy · n + ix`.
    pub fn occupied(&self) -> &[u8] {
        &self.occupied
    }

    /// Inflated obstacle cells (1 = within the inflation radius of an obstacle).
    pub fn inflated(&self) -> &[u8] {
        &self.inflated
    }

    /// Distance in metres from each cell centre to the nearest obstacle cell
    /// centre; `f32::INFINITY` when the grid has no obstacle.
    pub fn distance(&self) -> &[f32] {
        &self.distance
    }

    /// The free space the scan saw along each beam: what tells free from
    /// unknown (the grid itself holds only obstacles).
    pub fn beams(&self) -> &BeamFreeSpace {
        &self.beams
    }

    /// Number of raw obstacle cells.
    pub fn obstacle_count(&self) -> usize {
        self.occupied.iter().filter(|&&c| c != 0).count()
    }

    /// Distance (metres) from robot-frame point (x, y) to the nearest obstacle,
    /// measured between cell centres. Points outside the grid are unknown and
    /// reported as `f64::INFINITY` (the grid is sized to cover the planner's horizon).
    #[inline]
    pub fn obstacle_distance(&self, x: f64, y: f64) -> f64 {
        match self.geometry.index_of(x, y) {
            Some(i) => self.distance[i] as f64,
            None => f64::INFINITY,
        }
    }

    /// Clearance of a point robot at (x, y): obstacle distance minus the
    /// inflation radius. Zero or less means the point is in an inflated cell.
    #[inline]
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        // In f32 like the inflation test, so `clearance <= 0` ⇔ inflated cell exactly.
        match self.geometry.index_of(x, y) {
            Some(i) => (self.distance[i] - self.inflation_radius as f32) as f64,
            None => f64::INFINITY,
        }
    }

    /// The least [`Self::clearance`] of points every grid cell along the
    /// segment between two robot-frame points, both ends included; points
    /// within the inflation radius of the robot itself are skipped (what it
    /// already touches is the planner's business). `f64::INFINITY` when no
    /// point of it is near an obstacle, or when all of it lies outside the grid.
    pub fn segment_clearance(&self, from: (f64, f64), to: (f64, f64)) -> f64 {
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let length = dx.hypot(dy);
        if !(length.is_finite() && from.0.is_finite() && from.1.is_finite()) {
            return f64::NEG_INFINITY;
        }
        let own = self.inflation_radius;
        let samples = (length / self.geometry.resolution()).ceil().min(1e5) as usize;
        (0..=samples)
            .map(|i| {
                let t = if samples == 0 {
                    1.0
                } else {
                    i as f64 / samples as f64
                };
                (from.0 + t * dx, from.1 + t * dy)
            })
            .filter(|&(x, y)| x.hypot(y) > own)
            .map(|(x, y)| self.clearance(x, y))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether robot-frame point (x, y) lies outside every inflated obstacle.
    #[inline]
    pub fn is_free(&self, x: f64, y: f64) -> bool {
        match self.geometry.index_of(x, y) {
            Some(i) => self.inflated[i] == 0,
            None => true,
        }
    }

    /// Whether cell `(ix, iy)` is an inflated obstacle.
    pub fn is_inflated_cell(&self, ix: usize, iy: usize) -> bool {
        ix < self.geometry.n()
            && iy < self.geometry.n()
            && self.inflated[self.geometry.index(ix, iy)] != 0
    }

    /// Clears every cell (no obstacles) and forgets the scan's beams.
    pub fn clear(&mut self) {
        self.beams.clear();
        self.occupied.fill(0);
        self.inflated.fill(0);
        self.distance.fill(f32::INFINITY);
    }
}

#[cfg(test)]
mod tests {
    use crate::synthetic::point_map;

    #[test]
    fn the_clearance_of_a_segment_is_that_of_its_nearest_point() {
        // A post at (2.0, 1.0); the robot's own surroundings are skipped.
        let m = point_map(&[(2.0, 1.0), (0.0, 0.15)]);
        let far = m.segment_clearance((1.0, 0.0), (3.0, 0.0));
        assert!((far - 0.8).abs() < 0.05, "1 m from the post: {far}");
        // From the robot: the obstacle 0.15 m from it counts only beyond its radius.
        let own = m.segment_clearance((0.0, 0.0), (1.0, 0.0));
        assert!(own > 0.0 && own < 0.15, "{own}");
        let near = m.segment_clearance((1.0, 0.7), (3.0, 0.7));
        assert!((near - 0.1).abs() < 0.05, "0.3 m from it: {near}");
        assert!(
            m.segment_clearance((1.0, 1.0), (3.0, 1.0)) < 0.0,
            "through it"
        );
        // Outside the grid (it spans +-5 m): nothing known to be near.
        assert_eq!(m.segment_clearance((6.0, 6.0), (8.0, 6.0)), f64::INFINITY);
        assert_eq!(
            m.segment_clearance((f64::NAN, 0.0), (1.0, 0.0)),
            f64::NEG_INFINITY
        );
    }
}
