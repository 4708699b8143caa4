//! Camera images from bytes (JPEG or PNG), with the decoder's size and memory
//! limits set and truncation refused: a JPEG cut short decodes "successfully"
//! with a grey lower half, which a robot must not mistake for the world. A
//! JPEG must end with its end marker and decode in zune-jpeg's strict mode
//! (scan data that ends early, even before an appended FF D9, is an error).

use image::{ImageFormat, RgbImage};
use thiserror::Error;

/// Largest image side accepted, pixels.
pub const MAX_IMAGE_SIDE: u32 = 8192;
/// Largest allocation the decoder may make, bytes.
pub const MAX_DECODED_BYTES: u64 = 64 << 20;

/// Why bytes are not a usable image.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// Neither JPEG nor PNG (by the first bytes).
    #[error("not a JPEG or PNG image (it starts with {0})")]
    UnknownFormat(String),
    /// The JPEG's end-of-image marker (FF D9) is missing: the file or message was cut short.
    #[error(
        "the JPEG is truncated: {0} bytes without its end-of-image marker (FF D9); \
         its lower part would decode as grey"
    )]
    TruncatedJpeg(usize),
    /// The JPEG's scan data is cut short or corrupt (the decoder's strict mode
    /// says so), though it may end with FF D9: `image` alone would decode it
    /// with the rest a flat colour.
    #[error(
        "the JPEG's scan data is cut short or corrupt ({0}): \
         its lower part would decode as a flat colour"
    )]
    JpegScanData(String),
    /// The decoder refused the image.
    #[error("cannot decode the {format}: {message}")]
    Decode {
        /// `jpeg` or `png`.
        format: &'static str,
        /// The decoder's message.
        message: String,
    },
}

/// The format by the first bytes: JPEG (FF D8 FF) or PNG (its 8-byte signature).
pub fn sniff(bytes: &[u8]) -> Option<ImageFormat> {
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some(ImageFormat::Jpeg)
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(ImageFormat::Png)
    } else {
        None
    }
}

/// Whether a JPEG ends with its end-of-image marker (FF D9), ignoring the
/// zero or FF padding some cameras append after it.
pub fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let end = bytes.iter().rposition(|&b| b != 0x00).map_or(0, |i| i + 1);
    let body = &bytes[..end];
    body.ends_with(&[0xFF, 0xD9])
}

/// Decodes a JPEG or PNG into RGB, `format` given or sniffed from the bytes,
/// refusing truncated JPEGs and images beyond [`MAX_IMAGE_SIDE`] or
/// [`MAX_DECODED_BYTES`]. (A truncated PNG is already a decoder error.)
pub fn decode_rgb(bytes: &[u8], format: Option<ImageFormat>) -> Result<RgbImage, DecodeError> {
    let format = match format.or_else(|| sniff(bytes)) {
        Some(f) => f,
        None => {
            let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02X}")).collect();
            return Err(DecodeError::UnknownFormat(if head.is_empty() {
                "nothing: it is empty".into()
            } else {
                head.join(" ")
            }));
        }
    };
    let name = if format == ImageFormat::Png {
        "png"
    } else {
        "jpeg"
    };
    if format == ImageFormat::Jpeg {
        if !jpeg_is_complete(bytes) {
            return Err(DecodeError::TruncatedJpeg(bytes.len()));
        }
        return decode_jpeg_strict(bytes);
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| DecodeError::Decode {
        format: name,
        message: e.to_string(),
    })?;
    Ok(decoded.to_rgb8())
}

/// A JPEG through zune-jpeg (the decoder `image` uses), refusing one whose
/// scan data ends before the image does. zune-jpeg (like libjpeg) decodes
/// such a JPEG when an end marker follows the cut, zero-filling the rest (a
/// flat colour), and says nothing; without the end marker, in its strict
/// mode, it reports the scan data missing ("Premature end of buffer"). So a
/// baseline JPEG is decoded from its bytes up to, not including, its end
/// marker (a cut within the last row of blocks, 8 or 16 pixels, goes unseen). (A progressive JPEG cannot be read that way: it is decoded whole,
/// in strict mode; a cut one loses detail everywhere rather than a band.)
fn decode_jpeg_strict(bytes: &[u8]) -> Result<RgbImage, DecodeError> {
    const LOOK_AHEAD: usize = 16;
    use zune_core::bytestream::ZCursor;
    use zune_core::colorspace::ColorSpace;
    use zune_core::options::DecoderOptions;
    let side = MAX_IMAGE_SIDE as usize;
    let options = DecoderOptions::default()
        .set_strict_mode(true)
        .set_max_width(side)
        .set_max_height(side)
        .jpeg_set_out_colorspace(ColorSpace::RGB);
    let failed = |e: zune_jpeg::errors::DecodeErrors| DecodeError::Decode {
        format: "jpeg",
        message: e.to_string(),
    };
    let mut headers = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    headers.decode_headers().map_err(failed)?;
    let (Some((width, height)), Some(info)) = (headers.dimensions(), headers.info()) else {
        return Err(DecodeError::Decode {
            format: "jpeg",
            message: "no image size in its headers".into(),
        });
    };
    let rgb_bytes = width as u64 * height as u64 * 3;
    if rgb_bytes > MAX_DECODED_BYTES {
        return Err(DecodeError::Decode {
            format: "jpeg",
            message: format!(
                "{width}×{height} would take {rgb_bytes} bytes decoded: at most {MAX_DECODED_BYTES} are allowed"
            ),
        });
    }
    let data = if info.sof.is_progressive() {
        bytes.to_vec()
    } else {
        // Up to the end marker (jpeg_is_complete found it, maybe with padding
        // after), then zero bytes for the decoder's look-ahead (it reads up to
        // 8 bytes ahead and checks at each row of blocks that it has not run
        // out): a whole image then never runs out before its last row.
        let end = bytes.iter().rposition(|&b| b != 0x00).map_or(0, |i| i + 1);
        let mut data = Vec::with_capacity(end + LOOK_AHEAD);
        data.extend_from_slice(&bytes[..end.saturating_sub(2)]);
        data.extend([0u8; LOOK_AHEAD]);
        data
    };
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(&data[..]), options);
    let pixels = decoder
        .decode()
        .map_err(|e| DecodeError::JpegScanData(e.to_string()))?;
    RgbImage::from_raw(width as u32, height as u32, pixels).ok_or_else(|| DecodeError::Decode {
        format: "jpeg",
        message: format!("the decoder gave fewer pixels than its {width}×{height}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picture() -> RgbImage {
        RgbImage::from_fn(64, 48, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 5) as u8, 90])
        })
    }

    fn encoded(format: ImageFormat) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        picture().write_to(&mut out, format).unwrap();
        out.into_inner()
    }

    #[test]
    fn whole_images_decode() {
        for f in [ImageFormat::Jpeg, ImageFormat::Png] {
            let img = decode_rgb(&encoded(f), None).unwrap();
            assert_eq!(img.dimensions(), (64, 48));
        }
        // Baseline JPEGs of many kinds, from both encoders convoi meets (the
        // image crate's and jpeg-encoder's), decode: flat, narrow, grey, noisy.
        let noise = RgbImage::from_fn(640, 360, |x, y| {
            let h = (x.wrapping_mul(2654435761) ^ y.wrapping_mul(40503)) >> 7;
            image::Rgb([h as u8, (h >> 8) as u8, (h >> 16) as u8])
        });
        let cases = [
            noise,
            RgbImage::from_pixel(640, 480, image::Rgb([128, 128, 128])),
            RgbImage::from_pixel(16, 64, image::Rgb([10, 200, 30])),
            RgbImage::from_pixel(8, 8, image::Rgb([0, 0, 0])),
            RgbImage::from_fn(33, 17, |x, y| {
                image::Rgb([(x * 7) as u8, (y * 13) as u8, 0])
            }),
        ];
        for img in &cases {
            let mut out = std::io::Cursor::new(Vec::new());
            img.write_to(&mut out, ImageFormat::Jpeg).unwrap();
            let jpeg = out.into_inner();
            let back =
                decode_rgb(&jpeg, None).unwrap_or_else(|e| panic!("{:?}: {e}", img.dimensions()));
            assert_eq!(back.dimensions(), img.dimensions());
            for quality in [30, 85, 100] {
                let jpeg = crate::marking::encode_jpeg(img, quality).unwrap();
                let back = decode_rgb(&jpeg, None)
                    .unwrap_or_else(|e| panic!("{:?} q{quality}: {e}", img.dimensions()));
                assert_eq!(back.dimensions(), img.dimensions());
            }
        }
        // A progressive JPEG is decoded whole.
        let mut progressive = Vec::new();
        let mut encoder = jpeg_encoder::Encoder::new(&mut progressive, 85);
        encoder.set_progressive(true);
        let img = &cases[4];
        encoder
            .encode(img.as_raw(), 33, 17, jpeg_encoder::ColorType::Rgb)
            .unwrap();
        assert_eq!(
            decode_rgb(&progressive, None).unwrap().dimensions(),
            (33, 17)
        );
        // Zero padding after the end marker is allowed.
        let mut padded = encoded(ImageFormat::Jpeg);
        padded.extend([0u8; 16]);
        assert!(decode_rgb(&padded, Some(ImageFormat::Jpeg)).is_ok());
    }

    #[test]
    fn truncated_images_are_errors() {
        let jpeg = encoded(ImageFormat::Jpeg);
        // The image crate alone decodes this one, grey below the cut.
        let cut = &jpeg[..jpeg.len() * 2 / 3];
        assert!(image::load_from_memory(cut).is_ok());
        let err = decode_rgb(cut, None).unwrap_err();
        assert_eq!(err, DecodeError::TruncatedJpeg(cut.len()));
        assert!(err.to_string().contains("truncated"), "{err}");
        // Issue #21 item 10: cut at a third with the end marker appended.
        // The image crate decodes it, its lower two thirds a flat colour.
        let big = RgbImage::from_fn(320, 240, |x, y| {
            image::Rgb([
                (x * 7 % 256) as u8,
                (y * 3 % 256) as u8,
                ((x ^ y) % 256) as u8,
            ])
        });
        let mut out = std::io::Cursor::new(Vec::new());
        big.write_to(&mut out, ImageFormat::Jpeg).unwrap();
        let whole = out.into_inner();
        assert_eq!(decode_rgb(&whole, None).unwrap().dimensions(), (320, 240));
        for (num, den) in [(1, 3), (1, 2), (4, 5)] {
            let mut spliced = whole[..whole.len() * num / den].to_vec();
            spliced.extend([0xFF, 0xD9]);
            let padded = image::load_from_memory(&spliced).unwrap().to_rgb8();
            assert_eq!(padded.dimensions(), (320, 240));
            let err = decode_rgb(&spliced, None).unwrap_err();
            assert!(
                matches!(err, DecodeError::JpegScanData(_)),
                "{num}/{den}: {err:?}"
            );
            assert!(err.to_string().contains("cut short or corrupt"), "{err}");
        }
        let png = encoded(ImageFormat::Png);
        assert!(matches!(
            decode_rgb(&png[..png.len() / 2], None),
            Err(DecodeError::Decode { format: "png", .. })
        ));
    }

    #[test]
    fn unknown_bytes_name_what_they_start_with() {
        let err = decode_rgb(b"GIF89a...", None).unwrap_err();
        assert_eq!(
            err.to_string(),
            "not a JPEG or PNG image (it starts with 47 49 46 38)"
        );
        assert!(
            decode_rgb(b"", None)
                .unwrap_err()
                .to_string()
                .contains("empty")
        );
    }
}
