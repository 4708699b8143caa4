//! Index arithmetic of the square robot-centred grid.

/// Size and resolution of the n×n robot-centred grid, and conversions between
/// metric robot-frame points and cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    n: usize,
    resolution: f64,
    inv_resolution: f64,
    half: f64,
}

impl GridGeometry {
    /// A grid of `n × n` cells of `resolution` metres. Both must be positive
    /// (the platform config validates this before it gets here).
    pub fn new(n: usize, resolution: f64) -> Self {
        let n = n.max(1);
        let resolution = if resolution > 0.0 && resolution.is_finite() {
            resolution
        } else {
            0.05
        };
        Self {
            n,
            resolution,
            inv_resolution: 1.0 / resolution,
            half: (n / 2) as f64,
        }
    }

    /// Cells per side.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of cells, n².
    pub fn len(&self) -> usize {
        self.n * self.n
    }

    /// Whether the grid has no cells (never: n ≥ 1).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Edge length of a cell in metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Half the side length in metres: points with |x|, |y| below this (roughly) are inside.
    pub fn half_extent(&self) -> f64 {
        self.half * self.resolution
    }

    /// The cell holding robot-frame point (x, y), or `None` outside the grid.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = x * self.inv_resolution + self.half;
        let fy = y * self.inv_resolution + self.half;
        // The comparisons are false for NaN, so NaN points are outside.
        if fx >= 0.0 && fy >= 0.0 {
            let (ix, iy) = (fx as usize, fy as usize);
            if ix < self.n && iy < self.n {
                return Some((ix, iy));
            }
        }
        None
    }

    /// The storage index of the cell holding (x, y), or `None` outside.
    #[inline]
    pub fn index_of(&self, x: f64, y: f64) -> Option<usize> {
        self.cell_of(x, y).map(|(ix, iy)| self.index(ix, iy))
    }

    /// Storage index of cell `(ix, iy)`.
    #[inline]
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.n + ix
    }

    /// Robot-frame centre of cell `(ix, iy)`, metres.
    pub fn cell_center(&self, ix: usize, iy: usize) -> (f64, f64) {
        (
            (ix as f64 + 0.5 - self.half) * self.resolution,
            (iy as f64 + 0.5 - self.half) * self.resolution,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_sits_at_n_over_2() {
        let g = GridGeometry::new(200, 0.05);
        assert_eq!(g.cell_of(0.0, 0.0), Some((100, 100)));
        assert_eq!(g.cell_of(-0.001, -0.001), Some((99, 99)));
        assert_eq!(g.cell_of(4.99, -5.0), Some((199, 0)));
        assert_eq!(g.cell_of(5.0, 0.0), None);
        assert_eq!(g.cell_of(-5.01, 0.0), None);
        assert_eq!(g.cell_of(f64::NAN, 0.0), None);
        let (x, y) = g.cell_center(120, 80);
        assert_eq!(g.cell_of(x, y), Some((120, 80)));
        assert!((x - 1.025).abs() < 1e-12 && (y + 0.975).abs() < 1e-12);
    }
}
