//! Pillow's `Image.resize(..., BICUBIC)` for 8-bit RGB, bit for bit: a
//! separable convolution (horizontal pass, then vertical) with the bicubic
//! kernel a = −0.5 whose support is widened by the scale when downscaling,
//! fixed-point coefficients (22 fractional bits) and rounding to u8 after each
//! pass.

/// Fractional bits of Pillow's fixed-point coefficients (`32 - 8 - 2`).
const PRECISION_BITS: u32 = 22;
/// Half-width of the bicubic kernel at scale 1.
const SUPPORT: f64 = 2.0;

/// The bicubic kernel with a = −0.5 (Pillow's `bicubic_filter`).
fn bicubic(x: f64) -> f64 {
    const A: f64 = -0.5;
    let x = x.abs();
    if x < 1.0 {
        ((A + 2.0) * x - (A + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        (((x - 5.0) * x + 8.0) * x - 4.0) * A
    } else {
        0.0
    }
}

/// Per output pixel: the first input index, and the fixed-point weights from there.
struct Coeffs {
    bounds: Vec<(usize, usize)>,
    weights: Vec<i32>,
    ksize: usize,
}

/// Pillow's `precompute_coeffs` + `normalize_coeffs_8bpc` for the whole input range.
fn coeffs(in_size: usize, out_size: usize) -> Coeffs {
    let scale = in_size as f64 / out_size as f64;
    let filterscale = scale.max(1.0);
    let support = SUPPORT * filterscale;
    let ksize = support.ceil() as usize * 2 + 1;
    let mut bounds = Vec::with_capacity(out_size);
    let mut weights = vec![0i32; out_size * ksize];
    let mut pre = vec![0f64; ksize];
    for xx in 0..out_size {
        let center = (xx as f64 + 0.5) * scale;
        let ss = 1.0 / filterscale;
        // C's (int) truncates toward zero; the value is clamped at 0 anyway.
        let xmin = ((center - support + 0.5) as i64).max(0) as usize;
        let xmax = ((center + support + 0.5) as i64).min(in_size as i64) as usize;
        let count = xmax.saturating_sub(xmin).min(ksize);
        let mut total = 0.0;
        for (x, w) in pre.iter_mut().enumerate().take(count) {
            *w = bicubic((x as f64 + xmin as f64 - center + 0.5) * ss);
            total += *w;
        }
        for (x, w) in pre.iter().enumerate().take(count) {
            let w = if total != 0.0 { w / total } else { *w };
            let fixed = w * f64::from(1u32 << PRECISION_BITS);
            weights[xx * ksize + x] = if fixed < 0.0 {
                (fixed - 0.5) as i32
            } else {
                (fixed + 0.5) as i32
            };
        }
        bounds.push((xmin, count));
    }
    Coeffs {
        bounds,
        weights,
        ksize,
    }
}

/// Pillow's `clip8`: shift out the fraction and clamp to 0..=255.
fn clip8(acc: i32) -> u8 {
    (acc >> PRECISION_BITS).clamp(0, 255) as u8
}

/// Resize an interleaved RGB8 image (`width × height × 3`) to `out_w × out_h` like Pillow's BICUBIC.
pub fn resize_rgb8(src: &[u8], width: usize, height: usize, out_w: usize, out_h: usize) -> Vec<u8> {
    resize_crop_rgb8(src, (width, height), (out_w, out_h), (0, 0, out_w, out_h))
}

/// The `crop = (x0, y0, w, h)` window of [`resize_rgb8`]'s output, computing only
/// the pixels inside it (each output pixel depends only on its own row and
/// column weights, so this is exact).
pub fn resize_crop_rgb8(
    src: &[u8],
    (width, height): (usize, usize),
    (out_w, out_h): (usize, usize),
    (cx, cy, cw, ch): (usize, usize, usize, usize),
) -> Vec<u8> {
    let half = 1i32 << (PRECISION_BITS - 1);
    let cols = cx..cx + cw;
    // Horizontal pass (skipped when the width does not change, as in Pillow), only the crop's columns.
    let horizontal: Vec<u8> = if out_w != width {
        let c = coeffs(width, out_w);
        let mut out = vec![0u8; cw * height * 3];
        for (y, out_row) in out.chunks_exact_mut(cw * 3).enumerate() {
            let row = &src[y * width * 3..(y + 1) * width * 3];
            for (o, xx) in out_row.chunks_exact_mut(3).zip(cols.clone()) {
                let (xmin, count) = c.bounds[xx];
                let k = &c.weights[xx * c.ksize..xx * c.ksize + count];
                let px = &row[xmin * 3..(xmin + count) * 3];
                let mut acc = [half; 3];
                for (p, &w) in px.chunks_exact(3).zip(k) {
                    acc[0] += i32::from(p[0]) * w;
                    acc[1] += i32::from(p[1]) * w;
                    acc[2] += i32::from(p[2]) * w;
                }
                o[0] = clip8(acc[0]);
                o[1] = clip8(acc[1]);
                o[2] = clip8(acc[2]);
            }
        }
        out
    } else {
        let mut out = Vec::with_capacity(cw * height * 3);
        for y in 0..height {
            out.extend_from_slice(&src[(y * width + cx) * 3..(y * width + cx + cw) * 3]);
        }
        out
    };
    if out_h == height {
        return horizontal[cy * cw * 3..(cy + ch) * cw * 3].to_vec();
    }
    let c = coeffs(height, out_h);
    let mut out = vec![0u8; cw * ch * 3];
    let stride = cw * 3;
    let mut acc = vec![0i32; stride];
    for (out_row, yy) in out.chunks_exact_mut(stride).zip(cy..cy + ch) {
        let (ymin, count) = c.bounds[yy];
        let k = &c.weights[yy * c.ksize..yy * c.ksize + count];
        acc.fill(half);
        for (i, &w) in k.iter().enumerate() {
            let row = &horizontal[(ymin + i) * stride..(ymin + i + 1) * stride];
            for (a, &p) in acc.iter_mut().zip(row) {
                *a += i32::from(p) * w;
            }
        }
        for (o, &a) in out_row.iter_mut().zip(&acc) {
            *o = clip8(a);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_image_stays_constant() {
        let src = vec![77u8; 40 * 30 * 3];
        let out = resize_rgb8(&src, 40, 30, 13, 9);
        assert!(out.iter().all(|&v| v == 77));
    }

    #[test]
    fn crop_equals_the_window_of_the_full_resize() {
        let (w, h) = (37, 23);
        let src: Vec<u8> = (0..w * h * 3).map(|i| ((i * 7919) % 256) as u8).collect();
        let full = resize_rgb8(&src, w, h, 15, 11);
        let crop = resize_crop_rgb8(&src, (w, h), (15, 11), (3, 2, 9, 7));
        for y in 0..7 {
            assert_eq!(
                &crop[y * 27..(y + 1) * 27],
                &full[((y + 2) * 15 + 3) * 3..((y + 2) * 15 + 12) * 3]
            );
        }
    }

    #[test]
    fn kernel_weights_sum_to_one() {
        let c = coeffs(655, 224);
        for (xx, &(_, count)) in c.bounds.iter().enumerate() {
            let s: i64 = c.weights[xx * c.ksize..xx * c.ksize + count]
                .iter()
                .map(|&w| i64::from(w))
                .sum();
            assert!((s - (1 << PRECISION_BITS)).abs() < 8, "{xx}: {s}");
        }
    }
}
