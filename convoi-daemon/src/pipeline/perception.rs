//! What the pipeline perceives besides geometry, behind one trait: the
//! context of the camera image and whether a patch of it is paved. CLIP
//! ([`super::clip_perception`]), the simulator's ground truth, or nothing.

use image::RgbImage;

/// What the pipeline perceives besides geometry: the context (CLIP, or a
/// stand-in) and whether an image patch shows paved ground.
pub trait Perception {
    /// The most likely context of `image` and the probability of each, or
    /// `None` when context detection is unavailable.
    fn context(&mut self, image: &RgbImage) -> Option<ContextEstimate>;
    /// Whether the `size × size` patch of `image` centred on `pixel` is paved;
    /// `None` when it cannot tell.
    fn is_paved(&mut self, image: &RgbImage, pixel: (f64, f64), size: u32) -> Option<bool>;
}

/// The context name used when context detection is unavailable; queries for
/// it use the generic (no-CbP) prompt.
pub const UNKNOWN_CONTEXT: &str = "unknown";

/// A context estimate: c_max and p_i.
#[derive(Debug, Clone, PartialEq)]
pub struct ContextEstimate {
    /// The most likely context's name.
    pub name: String,
    /// Every context with its probability.
    pub probabilities: Vec<(String, f64)>,
}
