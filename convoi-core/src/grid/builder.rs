//! One step from a scan to a complete [`LocalMap`], reusing all buffers.

use super::{DistanceTransform, GridGeometry, LocalMap, ScanStats, occupancy::ScanRasterizer};
use crate::frames::Pose2;
use crate::scan::{LaserScan, ScanError};

/// How scans become grids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridOptions {
    /// Cells per side (the paper's n).
    pub n: usize,
    /// Cell edge in metres.
    pub resolution: f64,
    /// Obstacles are inflated by this radius (robot radius plus margin), metres.
    pub inflation_radius: f64,
    /// Pose of the lidar in the robot frame.
    pub lidar_extrinsic: Pose2,
    /// Treat −inf readings as an obstacle at `range_min`.
    pub too_close_is_obstacle: bool,
    /// A scan whose `range_max` is below this (metres) is refused
    /// ([`ScanError::RangeMaxTooShort`]): the platform's
    /// [`crate::planner::PlannerParams::stopping_range`]; 0 checks nothing.
    pub min_range_max: f64,
}

impl GridOptions {
    /// The paper's grid (200 × 0.05 m), lidar at the robot centre, −inf dropped,
    /// obstacles inflated by `inflation_radius`: what the tests and benchmarks use.
    pub fn paper(inflation_radius: f64) -> Self {
        Self {
            n: 200,
            resolution: 0.05,
            inflation_radius,
            lidar_extrinsic: Pose2::default(),
            too_close_is_obstacle: false,
            min_range_max: 0.0,
        }
    }
}

/// Builds O_t from scans: rasterize, distance transform, inflate. After the
/// first scan of a given beam layout it allocates nothing.
#[derive(Debug, Clone)]
pub struct GridBuilder {
    options: GridOptions,
    geometry: GridGeometry,
    rasterizer: ScanRasterizer,
    transform: DistanceTransform,
}

impl GridBuilder {
    /// A builder for grids described by `options`.
    pub fn new(options: GridOptions) -> Self {
        let geometry = GridGeometry::new(options.n, options.resolution);
        Self {
            options,
            geometry,
            rasterizer: ScanRasterizer::new(options.lidar_extrinsic, options.too_close_is_obstacle),
            transform: DistanceTransform::new(geometry.n(), geometry.n()),
        }
    }

    /// The grid geometry this builder produces.
    pub fn geometry(&self) -> GridGeometry {
        self.geometry
    }

    /// A map with this builder's geometry and inflation, to build into.
    pub fn new_map(&self) -> LocalMap {
        LocalMap::new(self.geometry, self.options.inflation_radius)
    }

    /// Replaces `map` with the grid of `scan`, and its free space beam by
    /// beam ([`LocalMap::beams`]). A scan with unusable header fields, a
    /// `range_max` below [`GridOptions::min_range_max`], no ranges, a beam
    /// count its angles do not imply, or mostly invalid readings
    /// ([`LaserScan::check_readings`]) is an error and leaves `map` untouched.
    pub fn build(&mut self, scan: &LaserScan, map: &mut LocalMap) -> Result<ScanStats, ScanError> {
        scan.validate()?;
        // In f32, the scan's precision: a range_max written as the bound passes.
        if scan.range_max < self.options.min_range_max as f32 {
            return Err(ScanError::RangeMaxTooShort {
                range_max: scan.range_max,
                needed: self.options.min_range_max,
            });
        }
        scan.check_readings()?;
        self.prepare(map);
        let mut stats = self
            .rasterizer
            .rasterize(scan, &self.geometry, &mut map.occupied);
        stats.missing = scan.missing_beams();
        map.beams.fill(
            scan,
            self.options.lidar_extrinsic,
            self.options.inflation_radius,
        );
        self.finish(map);
        Ok(stats)
    }

    /// Replaces `map` with a grid of the given robot-frame obstacle points
    /// (for simulated or recorded point obstacles).
    pub fn build_from_points(&mut self, points: &[(f64, f64)], map: &mut LocalMap) {
        self.prepare(map);
        map.beams.clear();
        for &(x, y) in points {
            if let Some(i) = self.geometry.index_of(x, y) {
                map.occupied[i] = 1;
            }
        }
        self.finish(map);
    }

    fn prepare(&self, map: &mut LocalMap) {
        if map.geometry != self.geometry {
            *map = self.new_map();
        }
        map.inflation_radius = self.options.inflation_radius;
        map.occupied.fill(0);
    }

    fn finish(&mut self, map: &mut LocalMap) {
        self.transform.compute_and_inflate(
            &map.occupied,
            self.geometry.resolution() as f32,
            self.options.inflation_radius as f32,
            &mut map.distance,
            &mut map.inflated,
        );
    }
}
