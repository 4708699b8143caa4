//! What `convoi mark --scan FILE` does with the scan JSON
//! (convoi-daemon/src/commands/mark.rs, `scan_from_json`): `quote_non_finite_json`,
//! then the JSON as a `LaserScan` (`angle_max` taken from `ranges` when the
//! file leaves it out), then `GridBuilder::build` with the
//! turtlebot2 platform's grid options; then the marker layout on that grid
//! (`place_markers`, without drawing), as `mark` does next.
//!
//! Input: the file, as lossy UTF-8.
#![no_main]

use convoi_core::camera::GroundHomography;
use convoi_core::config::{PlatformConfig, parse_platform};
use convoi_core::grid::GridBuilder;
use convoi_core::marking::{LabelStyle, MarkingParams, place_markers};
use convoi_core::scan::{LaserScan, quote_non_finite_json};
use libfuzzer_sys::fuzz_target;
use std::cell::RefCell;
use std::sync::OnceLock;

fn platform() -> &'static (PlatformConfig, GroundHomography) {
    static P: OnceLock<(PlatformConfig, GroundHomography)> = OnceLock::new();
    P.get_or_init(|| {
        let p = parse_platform(include_str!("../../config/turtlebot2.toml")).expect("turtlebot2");
        let h = p.camera.homography().expect("turtlebot2 homography");
        (p, h)
    })
}

thread_local! {
    static BUILDER: RefCell<Option<GridBuilder>> = const { RefCell::new(None) };
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let quoted = quote_non_finite_json(&text);
    let Ok(value) = serde_json::from_str::<serde_json::Value>(&quoted) else {
        return;
    };
    let given = value.get("angle_max").is_some();
    let Ok(mut scan) = serde_json::from_value::<LaserScan>(value) else {
        return;
    };
    if !given {
        scan.fill_angle_max();
    }
    let (platform, homography) = platform();
    // One builder for the run, as the daemon keeps one (it reuses its buffers).
    BUILDER.with(|b| {
        let mut b = b.borrow_mut();
        let builder = b.get_or_insert_with(|| GridBuilder::new(platform.grid_options()));
        let mut map = builder.new_map();
        let Ok(stats) = builder.build(&scan, &mut map) else {
            return;
        };
        assert!(stats.hits <= scan.ranges.len(), "{stats:?}");
        let params = MarkingParams {
            rows: platform.marker_rows(),
            columns: platform.marking.columns,
            row_spacing: platform.marking.row_spacing,
            column_spacing: platform.marking.column_spacing,
            mmvm: true,
        };
        let cam = &platform.camera;
        let _ = place_markers(
            &map,
            homography,
            (cam.width, cam.height),
            &params,
            &LabelStyle::default(),
        );
    });
});
