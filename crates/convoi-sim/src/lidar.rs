//! The 2-D lidar: one ring of beams cast with parry2d against walls,
//! obstacles and people, with the platform's mounting, the options' beam
//! count, field of view, range limits and seeded Gaussian noise.
//!
//! The lidar sees every wall, obstacle and person whatever its height (a
//! VLP-16 flattened to one ring). Ranges follow REP 117: no return within
//! `range_max` is `+inf`; something closer than `range_min` is `-inf`.

use crate::bodies::cast_person;
use crate::world::World;
use convoi_core::scan::LaserScan;
use rand_distr::{Distribution, Normal};

impl World {
    /// One scan, in the lidar's own frame, at the current sim time. Each call
    /// draws fresh noise from the seeded generator.
    pub fn scan(&mut self) -> LaserScan {
        let o = &self.options;
        let beams = o.lidar_beams.max(1);
        let fov = o.lidar_fov_deg.clamp(0.0, 360.0).to_radians();
        let full_circle = (o.lidar_fov_deg - 360.0).abs() < 1e-9;
        // All round: beams do not repeat the first angle; otherwise both ends are beams.
        let inc = if full_circle {
            fov / beams as f64
        } else if beams > 1 {
            fov / (beams - 1) as f64
        } else {
            0.0
        };
        let angle_min = -0.5 * fov;
        let (range_min, range_max) = (o.lidar_range_min, o.lidar_range_max);
        let noise = Normal::new(0.0, o.lidar_noise_std.max(0.0)).ok();
        let lidar = self.robot_pose().compose(self.lidar_mount);
        let origin = (lidar.x, lidar.y);
        let mut ranges = Vec::with_capacity(beams);
        for i in 0..beams {
            let a = lidar.yaw + angle_min + inc * i as f64;
            let dir = (a.cos(), a.sin());
            let mut best = self
                .statics
                .cast(origin, dir, range_max)
                .unwrap_or(f64::INFINITY);
            for p in &self.people {
                if let Some(t) = cast_person(p, origin, dir, best.min(range_max)) {
                    best = best.min(t);
                }
            }
            let e = noise
                .as_ref()
                .map(|n| n.sample(&mut self.lidar_rng))
                .unwrap_or(0.0);
            let r = if best >= range_max {
                f32::INFINITY
            } else if best < range_min {
                f32::NEG_INFINITY
            } else {
                (best + e).clamp(range_min, range_max) as f32
            };
            ranges.push(r);
        }
        LaserScan {
            angle_min: angle_min as f32,
            angle_max: (angle_min + inc * (beams - 1) as f64) as f32,
            angle_increment: inc as f32,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: range_min as f32,
            range_max: range_max as f32,
            ranges,
            intensities: Vec::new(),
        }
    }
}
