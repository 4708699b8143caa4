//! Helpers shared by the integration tests: maps from synthetic worlds and a
//! perfect unicycle to close the loop.
#![allow(dead_code)]

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions, LocalMap};
use convoi_core::planner::{PlannerParams, rollout::pose_at};
use convoi_core::synthetic::{LidarModel, Shape, scan};

/// Grid options of the paper: 200 × 0.05 m, inflated by `radius`.
pub fn options(radius: f64) -> GridOptions {
    GridOptions::paper(radius)
}

/// O_t seen from `pose` in a world of `shapes`, with a 720-beam lidar.
pub fn map_at(builder: &mut GridBuilder, shapes: &[Shape], pose: Pose2) -> LocalMap {
    let mut map = builder.new_map();
    let s = scan(shapes, pose, &LidarModel::full_circle(720));
    builder
        .build(&s, &mut map)
        .expect("synthetic scans are valid");
    map
}

/// Moves `pose` by (v, ω) for `dt` seconds, exactly.
pub fn step(pose: Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
    let (x, y, th) = pose_at(v, w, dt);
    pose.compose(Pose2::new(x, y, th))
}

/// The robot-frame points of the constant-velocity rollout of (v, ω), from the closed form.
pub fn rollout(params: &PlannerParams, v: f64, w: f64) -> Vec<(f64, f64)> {
    (1..=params.steps())
        .map(|k| {
            let (x, y, _) = pose_at(v, w, k as f64 * params.dt);
            (x, y)
        })
        .collect()
}
