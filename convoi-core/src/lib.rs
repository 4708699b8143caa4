//! # convoi-core
//!
//! The algorithms of CoNVOI (context-aware navigation with vision-language
//! models), free of I/O and async so that every piece can be unit-tested with
//! plain values and benchmarked without a runtime.
//!
//! - [`frames`]: poses and rigid transforms between the robot, odom and sensor frames.
//! - [`tf`]: the transform tree (tf2): frames, interpolated lookups between any two.
//! - [`time`]: integer-nanosecond stamps; [`odometry`]: odometry and its history.
//! - [`scan`]: the `sensor_msgs/LaserScan` data and its validity rules (REP 117).
//! - [`camera`]: the pinhole camera on the robot and the ground-plane homography.
//! - [`goal`]: when a goal is reached (position, heading), progress, speed limits.
//! - [`grid`]: the robot-centred occupancy grid O_t, inflation and the exact
//!   Euclidean distance field.
//! - [`marking`]: numbered candidate markers on the free space of the camera image.
//! - [`planner`]: the dynamic window approach with the reference-path cost (Q1, Q2).
//! - [`reference`], [`policy`]: reference paths in the odom frame, extrapolation, and when to query.
//! - [`metrics`]: the paper's evaluation metrics (Fréchet distance, path error, …).
//! - [`config`]: the platform TOML, its validation and the context catalogue.
//! - [`synthetic`]: analytic scans of simple worlds, for tests and benchmarks.
//! - [`quoted`]: strings from outside, cut to a bound where errors and logs quote them.
#![forbid(unsafe_code)]

#[macro_use]
mod config_words;
pub mod answer_check;
pub mod camera;
pub mod config;
pub mod frames;
pub mod goal;
pub mod grid;
pub mod marking;
pub mod metrics;
pub mod net;
pub mod odometry;
pub mod planner;
pub mod policy;
pub mod quoted;
pub mod reference;
pub mod scan;
pub mod synthetic;
pub mod tf;
pub mod time;
