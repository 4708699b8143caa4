//! Images from outside, decoded with the `image` crate as the workspace
//! builds it (png and jpeg only), through the project's one decoder
//! `convoi_core::camera::decode::decode_rgb` (its `image::Limits`: 8192 px a
//! side, 64 MiB; truncated JPEGs refused): with the format sniffed, as
//! `convoi vlm ask`, `mark` and `clip` read an image file, and as
//! `convoi_msgs::convert::image_from_compressed` reads a `CompressedImage`
//! off the wire; then CLIP's preprocessing (`convoi_clip::preprocess`) of
//! the result.
//! Images larger than 4096 × 4096 (by their header) are skipped so that a
//! legitimately huge image does not count as a timeout.
//!
//! Input: byte 0 picks the path (0: `decode_rgb` sniffing the format,
//! 1: a compressed png message, 2: a compressed jpeg message), the rest is
//! the file.
#![no_main]

use convoi_core::camera::decode::decode_rgb;
use convoi_msgs::convert;
use convoi_msgs::msgs::CompressedImage;
use libfuzzer_sys::fuzz_target;
use std::io::Cursor;

const MAX_SIDE: u32 = 4096;

/// The size the header states (read as `format`, else as the guessed
/// format), if the decoder can read one.
fn header_size(data: &[u8], format: Option<image::ImageFormat>) -> Option<(u32, u32)> {
    let reader = match format {
        Some(f) => image::ImageReader::with_format(Cursor::new(data), f),
        None => image::ImageReader::new(Cursor::new(data))
            .with_guessed_format()
            .ok()?,
    };
    reader.into_dimensions().ok()
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    let format = match which % 3 {
        0 => None,
        1 => Some(image::ImageFormat::Png),
        _ => Some(image::ImageFormat::Jpeg),
    };
    match header_size(bytes, format) {
        Some((w, h)) if w <= MAX_SIDE && h <= MAX_SIDE => {}
        // No readable header: the decoders must fail cleanly, and fast.
        None => {}
        Some(_) => return,
    }
    let rgb = match which % 3 {
        0 => decode_rgb(bytes, None).ok(),
        k => {
            let msg = CompressedImage {
                format: if k == 1 { "png" } else { "jpeg" }.into(),
                data: bytes.to_vec(),
                ..CompressedImage::default()
            };
            convert::image_from_compressed(&msg).ok()
        }
    };
    let Some(rgb) = rgb else {
        return;
    };
    match convoi_clip::preprocess(&rgb) {
        Ok(px) => assert_eq!(px.data.len(), 3 * 224 * 224),
        Err(_) => assert!(rgb.width() == 0 || rgb.height() == 0),
    }
});
