//! What the pipeline's unit tests share: the shipped platform, a
//! perception that calls every patch paved (or not), and a robot standing
//! in a corridor as the inputs say it.

use super::perception::{ContextEstimate, Perception};
use super::slots::InputSlots;
use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_core::synthetic::{LidarModel, corridor, scan};
use convoi_core::time::Stamp;
use image::RgbImage;

/// The shipped TurtleBot 2 platform file.
pub fn shipped_turtlebot() -> PlatformConfig {
    convoi_core::config::parse_platform(include_str!("../../../config/turtlebot2.toml"))
        .expect("the shipped TurtleBot 2 file parses")
}

/// Says "paved" or "unpaved" everywhere, and no context.
pub struct PavedIs(pub bool);

impl Perception for PavedIs {
    fn context(&mut self, _image: &RgbImage) -> Option<ContextEstimate> {
        None
    }
    fn is_paved(&mut self, _image: &RgbImage, _pixel: (f64, f64), _size: u32) -> Option<bool> {
        Some(self.0)
    }
}

/// The robot standing at `pose` in a 2 m corridor at `now`: its odometry,
/// a 720-beam scan and a blank camera image of `platform`'s size.
pub fn stand_in_corridor(slots: &InputSlots, platform: &PlatformConfig, now: Stamp, pose: Pose2) {
    slots.put_odom(
        now,
        convoi_core::odometry::Odometry {
            pose,
            v: 0.0,
            w: 0.0,
        },
    );
    slots.put_scan(
        now,
        scan(&corridor(2.0), pose, &LidarModel::full_circle(720)),
    );
    slots.put_image(
        now,
        RgbImage::new(platform.camera.width, platform.camera.height),
    );
}
