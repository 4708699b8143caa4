//! Shared helpers of the integration tests: platforms, marking the world's
//! camera view the way the pipeline does.
#![allow(dead_code)]

use convoi_core::camera::{CameraModel, GroundHomography};
use convoi_core::config::{Catalogue, PlatformConfig, parse_catalogue, parse_platform};
use convoi_core::frames::Pose2;
use convoi_core::grid::GridBuilder;
use convoi_core::marking::{LabelStyle, MarkerTable, MarkingParams, mark, place_markers};
use convoi_sim::World;

pub fn turtlebot() -> PlatformConfig {
    parse_platform(include_str!("../../../../config/turtlebot2.toml"))
        .unwrap_or_else(|e| panic!("turtlebot2.toml: {e}"))
}

pub fn catalogue() -> Catalogue {
    parse_catalogue(include_str!("../../../../config/contexts/default.toml"))
        .unwrap_or_else(|e| panic!("default.toml: {e}"))
}

/// The marking parameters for the robot's current context.
pub fn params(world: &World, platform: &PlatformConfig, cat: &Catalogue) -> MarkingParams {
    let rows = world
        .context()
        .and_then(|c| cat.get(c))
        .and_then(|c| c.rows)
        .unwrap_or_else(|| platform.marker_rows());
    MarkingParams {
        rows,
        columns: platform.marking.columns,
        row_spacing: platform.marking.row_spacing,
        column_spacing: platform.marking.column_spacing,
        mmvm: true,
    }
}

/// The platform camera shrunk to `width` pixels across (same field of view).
pub fn small_camera(platform: &PlatformConfig, width: u32) -> CameraModel {
    let mut cam = platform.camera.model();
    let k = cam.intrinsics;
    let height = (k.height as f64 * width as f64 / k.width as f64).round() as u32;
    cam.intrinsics = k.scaled_to(width, height);
    cam
}

/// Scans, builds O_t and places the markers of the camera view now (no image).
pub fn markers_now(
    world: &mut World,
    platform: &PlatformConfig,
    cat: &Catalogue,
) -> (MarkerTable, Pose2) {
    let pose = world.robot_pose();
    let scan = world.scan();
    let mut builder = GridBuilder::new(platform.grid_options());
    let mut map = builder.new_map();
    builder
        .build(&scan, &mut map)
        .unwrap_or_else(|e| panic!("scan: {e}"));
    let h = platform
        .camera
        .homography()
        .unwrap_or_else(|e| panic!("homography: {e}"));
    let k = platform.camera.intrinsics();
    let table = place_markers(
        &map,
        &h,
        (k.width, k.height),
        &params(world, platform, cat),
        &LabelStyle::default(),
    );
    (table, pose)
}

/// Renders a small camera view and marks it, as the pipeline does with the full one.
pub fn marked_frame(
    world: &mut World,
    platform: &PlatformConfig,
    cat: &Catalogue,
    width: u32,
) -> (image::RgbImage, MarkerTable, Pose2) {
    let pose = world.robot_pose();
    let scan = world.scan();
    let mut builder = GridBuilder::new(platform.grid_options());
    let mut map = builder.new_map();
    builder
        .build(&scan, &mut map)
        .unwrap_or_else(|e| panic!("scan: {e}"));
    let cam = small_camera(platform, width);
    let h = GroundHomography::from_camera(&cam).unwrap_or_else(|e| panic!("homography: {e}"));
    let frame = world.render_with(&cam);
    let marked = mark(
        &frame,
        &map,
        &h,
        &params(world, platform, cat),
        &LabelStyle::default(),
    );
    (marked.image, marked.table, pose)
}
