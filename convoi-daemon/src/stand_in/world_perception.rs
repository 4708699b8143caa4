//! The simulator's stand-ins for CLIP: the scenario's ground-truth context of
//! the robot's region, and ground-truth pavement under an image patch.

use crate::pipeline::perception::{ContextEstimate, Perception};
use convoi_sim::World;
use image::RgbImage;

/// Ground truth read off the simulated world (a stand-in for CLIP).
pub struct SimPerception<'a> {
    /// The world the image was rendered from.
    pub world: &'a World,
}

impl Perception for SimPerception<'_> {
    fn context(&mut self, _image: &RgbImage) -> Option<ContextEstimate> {
        let pose = self.world.robot_pose();
        let name = self
            .world
            .scenario()
            .context_at(pose.x, pose.y)?
            .to_string();
        Some(ContextEstimate {
            probabilities: vec![(name.clone(), 1.0)],
            name,
        })
    }

    fn is_paved(&mut self, image: &RgbImage, pixel: (f64, f64), size: u32) -> Option<bool> {
        // Sample the patch on a 5 × 5 lattice; paved when most ground samples are.
        let (w, h) = image.dimensions();
        let half = size as f64 / 2.0;
        let (mut paved, mut ground) = (0, 0);
        for i in 0..5 {
            for j in 0..5 {
                let u = (pixel.0 - half + size as f64 * (i as f64 + 0.5) / 5.0)
                    .clamp(0.0, w as f64 - 1.0);
                let v = (pixel.1 - half + size as f64 * (j as f64 + 0.5) / 5.0)
                    .clamp(0.0, h as f64 - 1.0);
                if let Some(p) = self.world.is_paved_pixel(u, v) {
                    ground += 1;
                    paved += usize::from(p);
                }
            }
        }
        (ground > 0).then_some(2 * paved > ground)
    }
}
