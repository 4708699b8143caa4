//! CLIP's image preprocessing (`clip.load(...)[1]`): resize the shorter side to
//! 224 with Pillow's bicubic, centre crop 224 × 224, RGB, scale to [0, 1],
//! normalise with CLIP's mean and std, NCHW float32.

use crate::bicubic::ResizeCrop;
use crate::error::ClipError;
use image::RgbImage;
use std::cell::RefCell;
use std::path::Path;
use std::sync::OnceLock;

/// CLIP's input side, pixels.
pub const INPUT_SIZE: usize = 224;
/// CLIP's per-channel mean (RGB).
pub const MEAN: [f32; 3] = [0.481_454_66, 0.457_827_5, 0.408_210_73];
/// CLIP's per-channel standard deviation (RGB).
#[allow(clippy::excessive_precision)] // CLIP's constants, digit for digit.
pub const STD: [f32; 3] = [0.268_629_54, 0.261_302_58, 0.275_777_11];

/// One preprocessed image: `[1, 3, 224, 224]` float32, channel-major.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelValues {
    /// `3 × 224 × 224` values, channel, row, column.
    pub data: Vec<f32>,
}

impl PixelValues {
    /// The tensor shape, `[1, 3, 224, 224]`.
    pub const SHAPE: [usize; 4] = [1, 3, INPUT_SIZE, INPUT_SIZE];
}

/// The resized size for a shorter side of 224, as torchvision's `Resize(224)` computes it.
pub fn resized_size(width: usize, height: usize) -> (usize, usize) {
    let s = INPUT_SIZE;
    if width <= height {
        (s, (s * height) / width)
    } else {
        ((s * width) / height, s)
    }
}

/// torchvision's `CenterCrop` offset: `int(round((size - crop) / 2))`, with Python's round-half-to-even.
fn crop_offset(size: usize) -> usize {
    let d = size - INPUT_SIZE;
    let half = d / 2;
    if d % 2 == 1 && half % 2 == 1 {
        half + 1
    } else {
        half
    }
}

/// `(v / 255 − mean) / std` for every u8 value and channel, computed with the
/// same f32 operations as per pixel, so the table is exact.
fn normalisation() -> &'static [[f32; 256]; 3] {
    static LUT: OnceLock<[[f32; 256]; 3]> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut lut = [[0f32; 256]; 3];
        for (ch, table) in lut.iter_mut().enumerate() {
            for (v, out) in table.iter_mut().enumerate() {
                *out = (f32::from(v as u8) / 255.0 - MEAN[ch]) / STD[ch];
            }
        }
        lut
    })
}

thread_local! {
    /// The resize plan of the last image size seen on this thread (a camera's frames all have one size).
    static PLAN: RefCell<Option<ResizeCrop>> = const { RefCell::new(None) };
}

/// Preprocess a decoded image.
pub fn preprocess(img: &RgbImage) -> Result<PixelValues, ClipError> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 {
        return Err(ClipError::EmptyImage {
            width: img.width(),
            height: img.height(),
        });
    }
    let data = PLAN.with(|plan| {
        let mut plan = plan.borrow_mut();
        if !plan.as_ref().is_some_and(|p| p.is_for(w, h)) {
            let (rw, rh) = resized_size(w, h);
            let (x0, y0) = (crop_offset(rw), crop_offset(rh));
            *plan = Some(ResizeCrop::new(
                (w, h),
                (rw, rh),
                (x0, y0, INPUT_SIZE, INPUT_SIZE),
            ));
        }
        plan.as_ref()
            .map(|p| p.run_planar(img.as_raw(), normalisation()))
            .unwrap_or_default()
    });
    Ok(PixelValues { data })
}

/// Read an image file (any format the `image` crate was built with), convert to RGB and preprocess it.
pub fn preprocess_file(path: &Path) -> Result<PixelValues, ClipError> {
    let img = image::open(path).map_err(|source| ClipError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    preprocess(&img.to_rgb8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_offsets_follow_torchvision() {
        assert_eq!(resized_size(450, 655), (224, 326));
        assert_eq!(resized_size(1280, 720), (398, 224));
        assert_eq!(resized_size(227, 1000), (224, 986));
        assert_eq!(resized_size(1000, 227), (986, 224));
        assert_eq!(resized_size(97, 97), (224, 224));
        assert_eq!(crop_offset(326), 51);
        // (451 - 224) / 2 = 113.5 rounds to 114, (449 - 224) / 2 = 112.5 to 112.
        assert_eq!(crop_offset(451), 114);
        assert_eq!(crop_offset(449), 112);
        // (281 - 224) / 2 = 28.5 rounds to 28, (283 - 224) / 2 = 29.5 to 30.
        assert_eq!(crop_offset(281), 28);
        assert_eq!(crop_offset(283), 30);
        assert_eq!(crop_offset(224), 0);
    }

    #[test]
    fn empty_image_is_an_error() {
        assert!(matches!(
            preprocess(&RgbImage::new(0, 5)),
            Err(ClipError::EmptyImage { .. })
        ));
    }
}
