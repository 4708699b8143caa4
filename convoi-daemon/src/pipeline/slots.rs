//! The newest inputs and the current reference path, shared without locks.
//!
//! Writers (the I/O side, the reference task) swap in a new `Arc`; the control
//! step only loads, which neither blocks nor allocates.

use arc_swap::ArcSwapOption;
use convoi_core::frames::Pose2;
use convoi_core::reference::ReferencePath;
use convoi_core::scan::LaserScan;
use image::RgbImage;
use std::sync::Arc;

/// A value with the time it was measured, seconds on the side's clock
/// (sim time in the simulator, ROS time on the robot).
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped<T> {
    /// Measurement time, seconds.
    pub stamp: f64,
    /// The value.
    pub value: T,
}

/// `nav_msgs/Odometry` as the pipeline uses it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// Pose in the odom frame.
    pub pose: Pose2,
    /// Forward velocity, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
}

/// Every input of the pipeline, newest value each.
#[derive(Debug, Default)]
pub struct InputSlots {
    /// The newest laser scan (lidar frame).
    pub scan: ArcSwapOption<Stamped<LaserScan>>,
    /// The newest odometry.
    pub odom: ArcSwapOption<Stamped<Odometry>>,
    /// The newest camera image (rectified RGB).
    pub image: ArcSwapOption<Stamped<RgbImage>>,
    /// The goal, odom frame.
    pub goal: ArcSwapOption<Stamped<(f64, f64)>>,
    /// The reference path the planner follows (odom frame), if any.
    pub reference: ArcSwapOption<ReferencePath>,
}

impl InputSlots {
    /// Publishes a scan.
    pub fn put_scan(&self, stamp: f64, scan: LaserScan) {
        self.scan
            .store(Some(Arc::new(Stamped { stamp, value: scan })));
    }

    /// Publishes odometry.
    pub fn put_odom(&self, stamp: f64, odom: Odometry) {
        self.odom
            .store(Some(Arc::new(Stamped { stamp, value: odom })));
    }

    /// Publishes a camera image.
    pub fn put_image(&self, stamp: f64, image: RgbImage) {
        self.image.store(Some(Arc::new(Stamped {
            stamp,
            value: image,
        })));
    }

    /// Sets the goal (odom frame).
    pub fn put_goal(&self, stamp: f64, goal: (f64, f64)) {
        self.goal
            .store(Some(Arc::new(Stamped { stamp, value: goal })));
    }

    /// Replaces (or with `None` clears) the reference path.
    pub fn put_reference(&self, path: Option<ReferencePath>) {
        self.reference.store(path.map(Arc::new));
    }
}
