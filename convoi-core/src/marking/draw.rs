//! Drawing the numbers in the paper's style (yellow on a dark disc, readable
//! on any background) and encoding the result as JPEG for the VLM.

use super::table::MarkerTable;
use ab_glyph::{FontRef, PxScale};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_text_mut};
use std::sync::OnceLock;
use thiserror::Error;

/// DejaVu Sans Bold, subset to the digits (see `assets/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans-Bold-digits.ttf");

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
        .as_ref()
}

/// How labels look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelStyle {
    /// Text height as a fraction of the image height.
    pub size_fraction: f64,
    /// Smallest text height, pixels.
    pub min_px: f64,
    /// Least space between two labels, pixels.
    pub gap: f64,
    /// Number colour.
    pub text: [u8; 3],
    /// Disc colour.
    pub disc: [u8; 3],
}

impl Default for LabelStyle {
    /// Yellow numbers, 1/22 of the image height, on a near-black disc with a yellow ring.
    fn default() -> Self {
        Self {
            size_fraction: 1.0 / 22.0,
            min_px: 12.0,
            gap: 2.0,
            text: [255, 221, 0],
            disc: [20, 20, 20],
        }
    }
}

impl LabelStyle {
    /// Text size for an image `height` pixels tall.
    pub fn font_px(&self, height: u32) -> f64 {
        (height as f64 * self.size_fraction).max(self.min_px)
    }

    /// Disc radius that holds a `digits`-digit number at `px`.
    pub fn radius(&self, px: f64, digits: usize) -> f64 {
        let sample = "8".repeat(digits.max(1));
        let (w, h) = match font().and_then(|f| ink_bounds(f, PxScale::from(px as f32), &sample)) {
            Some((x0, y0, x1, y1)) => ((x1 - x0) as f64, (y1 - y0) as f64),
            None => (0.6 * px * digits as f64, 0.75 * px),
        };
        0.5 * w.max(h) + 0.3 * px
    }
}

/// A copy of `image` with every marker of `table` drawn on it.
pub fn draw_markers(image: &RgbImage, table: &MarkerTable, style: &LabelStyle) -> RgbImage {
    let mut out = image.clone();
    for m in &table.markers {
        let (cx, cy) = (
            m.label_center.0.round() as i32,
            m.label_center.1.round() as i32,
        );
        let r = m.label_radius.round() as i32;
        draw_filled_circle_mut(&mut out, (cx, cy), r, Rgb(style.disc));
        draw_hollow_circle_mut(&mut out, (cx, cy), r, Rgb(style.text));
        let Some(f) = font() else { continue };
        let text = m.number.to_string();
        let scale = PxScale::from(m.label_px as f32);
        // Centre the digits' ink (not the line box) on the disc.
        let Some((x0, y0, x1, y1)) = ink_bounds(f, scale, &text) else {
            continue;
        };
        let x = (m.label_center.0 - 0.5 * (x0 + x1) as f64).round() as i32;
        let y = (m.label_center.1 - 0.5 * (y0 + y1) as f64).round() as i32;
        draw_text_mut(&mut out, Rgb(style.text), x, y, scale, f, &text);
    }
    out
}

/// The inked box of `text` drawn at the origin by `draw_text_mut` (which puts
/// the baseline at the font's ascent), as (x0, y0, x1, y1) pixels.
fn ink_bounds(f: &FontRef<'_>, scale: PxScale, text: &str) -> Option<(f32, f32, f32, f32)> {
    use ab_glyph::{Font, ScaleFont, point};
    let sf = f.as_scaled(scale);
    let mut x = 0.0;
    let mut bounds: Option<(f32, f32, f32, f32)> = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        let glyph = id.with_scale_and_position(scale, point(x, sf.ascent()));
        x += sf.h_advance(id);
        if let Some(g) = f.outline_glyph(glyph) {
            let b = g.px_bounds();
            bounds = Some(match bounds {
                None => (b.min.x, b.min.y, b.max.x, b.max.y),
                Some((a, b2, c2, d)) => (
                    a.min(b.min.x),
                    b2.min(b.min.y),
                    c2.max(b.max.x),
                    d.max(b.max.y),
                ),
            });
        }
    }
    bounds
}

/// JPEG encoding failed.
#[derive(Debug, Error)]
pub enum EncodeError {
    /// Baseline JPEG is limited to 65535 pixels per side.
    #[error("a {width}×{height} image is too large for JPEG (at most 65535 pixels per side)")]
    TooLarge {
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// The encoder failed.
    #[error("JPEG encoding failed: {0}")]
    Encoder(#[from] jpeg_encoder::EncodingError),
}

/// Encodes `image` as a baseline JPEG of `quality` (1–100) for the VLM.
pub fn encode_jpeg(image: &RgbImage, quality: u8) -> Result<Vec<u8>, EncodeError> {
    let (width, height) = image.dimensions();
    let too_large = || EncodeError::TooLarge { width, height };
    let w16 = u16::try_from(width).map_err(|_| too_large())?;
    let h16 = u16::try_from(height).map_err(|_| too_large())?;
    let mut buf = Vec::with_capacity((width as usize * height as usize) / 4);
    jpeg_encoder::Encoder::new(&mut buf, quality.clamp(1, 100)).encode(
        image.as_raw(),
        w16,
        h16,
        jpeg_encoder::ColorType::Rgb,
    )?;
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::marking::{Marker, MarkerTable};

    /// The ink of each number sits centred in its disc.
    #[test]
    fn numbers_are_centred_in_their_discs() {
        let style = LabelStyle::default();
        for (number, px) in [(7u32, 32.0), (18, 32.0), (3, 14.0), (42, 60.0)] {
            let r = style.radius(px, number.to_string().len());
            let table = MarkerTable {
                image_size: (200, 200),
                mmvm: true,
                markers: vec![Marker {
                    number,
                    row: 1,
                    column: 1,
                    cell: None,
                    point: (1.0, 0.0),
                    pixel: (100.0, 100.0),
                    label_center: (100.0, 100.0),
                    label_radius: r,
                    label_px: px,
                    beyond_grid: false,
                }],
                dropped: vec![],
            };
            let img = draw_markers(&RgbImage::new(200, 200), &table, &style);
            let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
            for (x, y, p) in img.enumerate_pixels() {
                let d = (x as f64 - 100.0).hypot(y as f64 - 100.0);
                if d < r - 2.5 && p.0[0] > 128 && p.0[2] < 100 {
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                }
            }
            assert!(x1 > x0 && y1 > y0, "no ink for {number}");
            let (cx, cy) = ((x0 + x1) as f64 / 2.0, (y0 + y1) as f64 / 2.0);
            assert!(
                (cx - 100.0).abs() <= 1.5 && (cy - 100.0).abs() <= 1.5,
                "{number} at {px}px: ink centred at ({cx}, {cy})"
            );
            // The ink fits inside the disc.
            assert!(((x1 - x0) as f64) < 2.0 * r && ((y1 - y0) as f64) < 2.0 * r);
        }
    }
}
