//! Pillow's `Image.resize(..., BICUBIC)` for 8-bit RGB, bit for bit: a
//! separable convolution with the bicubic kernel a = −0.5 whose support is
//! widened by the scale when downscaling, fixed-point coefficients (22
//! fractional bits) and rounding to u8 after each pass.
//!
//! Because of that rounding the order of the two passes shows in the result
//! (by up to ~20 levels on noisy edges). Pillow 13 (`ImagingResampleInner`)
//! runs the horizontal pass first, except when the height shrinks by more than
//! twice as many pixels as the width does: then the vertical pass comes first
//! — [`vertical_first`], which tall images (aspect ratio above ~2) meet.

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

/// Per output pixel of a range: the first input index, the tap count, and the fixed-point weights.
#[derive(Debug, Clone)]
struct Coeffs {
    bounds: Vec<(usize, usize)>,
    weights: Vec<i32>,
    ksize: usize,
}

impl Coeffs {
    /// The weights of the `i`-th output pixel of the range.
    fn taps(&self, i: usize) -> (usize, &[i32]) {
        let (min, count) = self.bounds[i];
        (min, &self.weights[i * self.ksize..i * self.ksize + count])
    }
}

/// Pillow's `precompute_coeffs` + `normalize_coeffs_8bpc`, for the output pixels `range` only.
fn coeffs(in_size: usize, out_size: usize, range: std::ops::Range<usize>) -> Coeffs {
    let scale = in_size as f64 / out_size as f64;
    let filterscale = scale.max(1.0);
    let support = SUPPORT * filterscale;
    let ksize = support.ceil() as usize * 2 + 1;
    let mut bounds = Vec::with_capacity(range.len());
    let mut weights = vec![0i32; range.len() * ksize];
    let mut pre = vec![0f64; ksize];
    for (i, xx) in range.enumerate() {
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
            weights[i * ksize + x] = if fixed < 0.0 {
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
#[inline(always)]
fn clip8(acc: i32) -> u8 {
    (acc >> PRECISION_BITS).clamp(0, 255) as u8
}

/// Pillow's rounding offset, added before the shift.
const HALF: i32 = 1 << (PRECISION_BITS - 1);

/// Whether Pillow 13 runs the vertical pass first for a `width × height` →
/// `out_w × out_h` resize (`ImagingResampleInner`'s `horizontal_first` is
/// false): the height shrinks, and by more than twice what the width shrinks.
/// It only matters when both sides change.
pub fn vertical_first((width, height): (usize, usize), (out_w, out_h): (usize, usize)) -> bool {
    let shrink = |from: usize, to: usize| from as i128 - to as i128;
    let dy = shrink(height, out_h);
    dy > 0 && dy > shrink(width, out_w) * 2
}

/// One row of the horizontal pass: `out` gets one RGB pixel per output column of `c`.
#[inline(always)]
fn horizontal_row_generic(row: &[u8], c: &Coeffs, out: &mut [u8]) {
    for (i, o) in out.chunks_exact_mut(3).enumerate() {
        let (xmin, k) = c.taps(i);
        let px = &row[xmin * 3..(xmin + k.len()) * 3];
        let Some((last, head)) = k.split_last() else {
            o.fill(clip8(HALF));
            continue;
        };
        // Four lanes (RGB + one ignored) so that each tap is one vector multiply-add;
        // the last tap is done with three lanes so as not to read past the row.
        let mut acc = [HALF; 4];
        for (p, &w) in px.windows(4).step_by(3).zip(head) {
            let p: &[u8; 4] = match p.try_into() {
                Ok(p) => p,
                Err(_) => continue, // windows(4) are 4 long
            };
            for lane in 0..4 {
                acc[lane] += i32::from(p[lane]) * w;
            }
        }
        let p = &px[head.len() * 3..];
        for lane in 0..3 {
            acc[lane] += i32::from(p[lane]) * last;
        }
        o[0] = clip8(acc[0]);
        o[1] = clip8(acc[1]);
        o[2] = clip8(acc[2]);
    }
}

/// Rows the SSE4.1 horizontal pass does at once (they share the weights).
#[cfg(target_arch = "x86_64")]
const ROWS_AT_ONCE: usize = 4;

/// [`horizontal_row_generic`] with SSE4.1, for [`ROWS_AT_ONCE`] rows at once:
/// per tap, one weight broadcast, and per row one widening load (`pmovzxbd` of
/// the pixel's RGB and the next byte, whose lane is dropped), one `pmulld` and
/// one `paddd` — the same integer arithmetic, so the same result.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse4.1")]
fn horizontal_rows_sse41(rows: [&[u8]; ROWS_AT_ONCE], c: &Coeffs, outs: [&mut [u8]; ROWS_AT_ONCE]) {
    use std::arch::x86_64::{
        __m128i, _mm_add_epi32, _mm_cvtepu8_epi32, _mm_cvtsi32_si128, _mm_cvtsi128_si32,
        _mm_mullo_epi32, _mm_packus_epi16, _mm_packus_epi32, _mm_set1_epi32, _mm_srai_epi32,
    };
    #[inline]
    #[target_feature(enable = "sse4.1")]
    fn widen(p: [u8; 4]) -> __m128i {
        _mm_cvtepu8_epi32(_mm_cvtsi32_si128(i32::from_le_bytes(p)))
    }
    /// `clip8` of each lane, in the low bytes (unsigned saturation of the
    /// shifted value to 0..=65535 and then 0..=255 is the clamp to 0..=255).
    #[inline]
    #[target_feature(enable = "sse4.1")]
    fn clip(acc: __m128i) -> [u8; 4] {
        let v = _mm_srai_epi32::<{ PRECISION_BITS as i32 }>(acc);
        let v = _mm_packus_epi16(_mm_packus_epi32(v, v), v);
        _mm_cvtsi128_si32(v).to_le_bytes()
    }
    let [o0, o1, o2, o3] = outs;
    let outs = o0
        .chunks_exact_mut(3)
        .zip(o1.chunks_exact_mut(3))
        .zip(o2.chunks_exact_mut(3))
        .zip(o3.chunks_exact_mut(3));
    for (i, (((q0, q1), q2), q3)) in outs.enumerate() {
        let (xmin, k) = c.taps(i);
        let span = xmin * 3..(xmin + k.len()) * 3;
        let px = rows.map(|r| &r[span.clone()]);
        let Some((&last, head)) = k.split_last() else {
            for q in [q0, q1, q2, q3] {
                q.fill(clip8(HALF));
            }
            continue;
        };
        let mut acc = [_mm_set1_epi32(HALF); ROWS_AT_ONCE];
        for (t, &w) in head.iter().enumerate() {
            let w = _mm_set1_epi32(w);
            for (a, p) in acc.iter_mut().zip(&px) {
                let p = &p[t * 3..t * 3 + 4];
                *a = _mm_add_epi32(*a, _mm_mullo_epi32(widen([p[0], p[1], p[2], p[3]]), w));
            }
        }
        let w = _mm_set1_epi32(last);
        let t = head.len() * 3;
        for ((a, p), q) in acc.iter_mut().zip(&px).zip([q0, q1, q2, q3]) {
            let p = &p[t..t + 3];
            *a = _mm_add_epi32(*a, _mm_mullo_epi32(widen([p[0], p[1], p[2], 0]), w));
            q.copy_from_slice(&clip(*a)[..3]);
        }
    }
}

/// The vertical pass's inner loop, `acc += w · row`.
#[inline(always)]
fn accumulate_generic(acc: &mut [i32], row: &[u8], w: i32) {
    for (a, &p) in acc.iter_mut().zip(row) {
        *a += i32::from(p) * w;
    }
}

/// [`accumulate_generic`] compiled for SSE4.1 (vectorised with `pmulld`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse4.1")]
fn accumulate_sse41(acc: &mut [i32], row: &[u8], w: i32) {
    accumulate_generic(acc, row, w)
}

/// `acc += w · row`, with the best code path this CPU has.
fn accumulate(acc: &mut [i32], row: &[u8], w: i32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("sse4.1") {
        // SAFETY: the CPU has SSE4.1 (checked just above), the only requirement of the call.
        return unsafe { accumulate_sse41(acc, row, w) };
    }
    accumulate_generic(acc, row, w)
}

/// The horizontal pass over `rows` of `src` (rows of `stride_in` bytes, column 0
/// at byte 0 of the row as `c`'s bounds expect) into `out`, one row of
/// `c`'s output pixels per input row, rounded to u8 as Pillow does.
fn horizontal_pass(
    src: &[u8],
    stride_in: usize,
    rows: std::ops::Range<usize>,
    c: &Coeffs,
    out: &mut [u8],
) {
    let stride = c.bounds.len() * 3;
    if stride == 0 {
        return;
    }
    let row = |y: usize| &src[y * stride_in..(y + 1) * stride_in];
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("sse4.1") {
        let groups = out.chunks_exact_mut(stride * ROWS_AT_ONCE);
        for (block, y) in groups.zip(rows.clone().step_by(ROWS_AT_ONCE)) {
            let mut outs = block.chunks_exact_mut(stride);
            let (Some(o0), Some(o1), Some(o2), Some(o3)) =
                (outs.next(), outs.next(), outs.next(), outs.next())
            else {
                break;
            };
            let rows4 = [row(y), row(y + 1), row(y + 2), row(y + 3)];
            // SAFETY: the CPU has SSE4.1 (checked just above), the only requirement of the call.
            unsafe { horizontal_rows_sse41(rows4, c, [o0, o1, o2, o3]) };
            done += ROWS_AT_ONCE;
        }
    }
    for (out_row, y) in out.chunks_exact_mut(stride).zip(rows).skip(done) {
        horizontal_row_generic(row(y), c, out_row);
    }
}

/// One output row of the vertical pass: `out = clip8(½ + Σ w · row)` over the
/// taps `(first, weights)`, row `first + i` being the bytes `span` of the
/// `stride`-byte row `first + i` of `src`. `acc` is scratch, `out.len()` long.
fn vertical_row(
    src: &[u8],
    stride: usize,
    span: &std::ops::Range<usize>,
    (first, k): (usize, &[i32]),
    acc: &mut [i32],
    out: &mut [u8],
) {
    acc.fill(HALF);
    for (i, &w) in k.iter().enumerate() {
        let start = (first + i) * stride;
        accumulate(acc, &src[start + span.start..start + span.end], w);
    }
    for (o, &a) in out.iter_mut().zip(acc.iter()) {
        *o = clip8(a);
    }
}

/// Everything about one resize + crop that does not depend on the pixels:
/// the fixed-point weights of the crop's columns and rows, the order of the
/// passes, and which input rows and columns the crop needs. Build it once per
/// image size and reuse it.
#[derive(Debug, Clone)]
pub struct ResizeCrop {
    width: usize,
    height: usize,
    crop_w: usize,
    crop_h: usize,
    /// Horizontal weights of the crop's columns (`None`: the width does not
    /// change). With [`Self::vertical_first`] their bounds are relative to `col_range.start`.
    cols: Option<Coeffs>,
    /// First crop column (when the width does not change).
    col0: usize,
    /// Vertical weights of the crop's rows (`None`: the height does not change).
    rows: Option<Coeffs>,
    /// The input rows the crop needs.
    row_range: std::ops::Range<usize>,
    /// The input columns the crop needs (used when the vertical pass comes first).
    col_range: std::ops::Range<usize>,
    /// Pillow's order for this size: vertical pass first (both sides change).
    vertical_first: bool,
}

/// The input indices the taps of `c` cover, `fallback` without weights.
fn span(c: Option<&Coeffs>, fallback: std::ops::Range<usize>) -> std::ops::Range<usize> {
    match c {
        Some(c) => {
            let first = c.bounds.iter().map(|b| b.0).min().unwrap_or(0);
            let end = c.bounds.iter().map(|b| b.0 + b.1).max().unwrap_or(0);
            first..end.max(first)
        }
        None => fallback,
    }
}

impl ResizeCrop {
    /// Plan the `crop = (x0, y0, w, h)` window of the `width × height` → `out_w × out_h` resize.
    pub fn new(
        (width, height): (usize, usize),
        (out_w, out_h): (usize, usize),
        (cx, cy, cw, ch): (usize, usize, usize, usize),
    ) -> Self {
        let mut cols = (out_w != width).then(|| coeffs(width, out_w, cx..cx + cw));
        let rows = (out_h != height).then(|| coeffs(height, out_h, cy..cy + ch));
        let row_range = span(rows.as_ref(), cy..cy + ch);
        let col_range = span(cols.as_ref(), cx..cx + cw);
        let v_first =
            cols.is_some() && rows.is_some() && vertical_first((width, height), (out_w, out_h));
        if v_first && let Some(c) = &mut cols {
            // The vertical pass keeps only the needed columns (Pillow shifts its
            // vertical bounds the same way for the needed rows).
            for b in &mut c.bounds {
                b.0 -= col_range.start;
            }
        }
        Self {
            width,
            height,
            crop_w: cw,
            crop_h: ch,
            cols,
            col0: cx,
            rows,
            row_range,
            col_range,
            vertical_first: v_first,
        }
    }

    /// Whether this plan is for a `width × height` input.
    pub fn is_for(&self, width: usize, height: usize) -> bool {
        self.width == width && self.height == height
    }

    /// The horizontal pass over the needed input rows: `row_range.len()` rows of
    /// `crop_w` RGB pixels, rounded to u8 as Pillow does.
    fn horizontal(&self, src: &[u8]) -> Vec<u8> {
        let stride_in = self.width * 3;
        let stride = self.crop_w * 3;
        let rows = self.row_range.clone();
        let mut out = vec![0u8; rows.len() * stride];
        match &self.cols {
            Some(c) => horizontal_pass(src, stride_in, rows, c, &mut out),
            None => {
                for (o, y) in out.chunks_exact_mut(stride).zip(rows) {
                    let start = y * stride_in + self.col0 * 3;
                    o.copy_from_slice(&src[start..start + stride]);
                }
            }
        }
        out
    }

    /// The vertical pass after the horizontal one: calls `emit(row, pixels)`
    /// with each crop row's `crop_w × 3` u8 values.
    fn vertical(&self, horizontal: &[u8], mut emit: impl FnMut(usize, &[u8])) {
        let stride = self.crop_w * 3;
        let first = self.row_range.start;
        let Some(c) = &self.rows else {
            for (y, row) in horizontal
                .chunks_exact(stride)
                .take(self.crop_h)
                .enumerate()
            {
                emit(y, row);
            }
            return;
        };
        let mut acc = vec![0i32; stride];
        let mut row_out = vec![0u8; stride];
        for y in 0..self.crop_h {
            let (ymin, k) = c.taps(y);
            vertical_row(
                horizontal,
                stride,
                &(0..stride),
                (ymin - first, k),
                &mut acc,
                &mut row_out,
            );
            emit(y, &row_out);
        }
    }

    /// Both passes, vertical first (both weights present): the vertical pass over
    /// the needed input columns, then the horizontal one; calls `emit(row, pixels)`
    /// with each crop row's `crop_w × 3` u8 values.
    fn vertical_then_horizontal(
        &self,
        src: &[u8],
        rows: &Coeffs,
        cols: &Coeffs,
        mut emit: impl FnMut(usize, &[u8]),
    ) {
        let span = self.col_range.start * 3..self.col_range.end * 3;
        let stride_v = span.len();
        let mut vertical = vec![0u8; self.crop_h * stride_v];
        let mut acc = vec![0i32; stride_v];
        for (y, out) in vertical.chunks_exact_mut(stride_v).enumerate() {
            vertical_row(src, self.width * 3, &span, rows.taps(y), &mut acc, out);
        }
        let stride = self.crop_w * 3;
        let mut out = vec![0u8; self.crop_h * stride];
        horizontal_pass(&vertical, stride_v, 0..self.crop_h, cols, &mut out);
        for (y, row) in out.chunks_exact(stride).enumerate() {
            emit(y, row);
        }
    }

    /// The resize + crop in Pillow's order: calls `emit(row, pixels)` with each
    /// crop row's `crop_w × 3` u8 values.
    fn resize(&self, src: &[u8], emit: impl FnMut(usize, &[u8])) {
        if self.crop_w == 0 || self.crop_h == 0 {
            return;
        }
        match (&self.rows, &self.cols) {
            (Some(rows), Some(cols)) if self.vertical_first => {
                self.vertical_then_horizontal(src, rows, cols, emit)
            }
            _ => self.vertical(&self.horizontal(src), emit),
        }
    }

    /// The crop of the resized `src` (interleaved RGB8, `width × height × 3`), `crop_w × crop_h × 3` u8.
    ///
    /// Panics if `src` is not `width × height × 3` bytes.
    pub fn run(&self, src: &[u8]) -> Vec<u8> {
        assert_eq!(src.len(), self.width * self.height * 3, "input size");
        let stride = self.crop_w * 3;
        let mut out = vec![0u8; self.crop_h * stride];
        self.resize(src, |y, row| {
            out[y * stride..(y + 1) * stride].copy_from_slice(row)
        });
        out
    }

    /// The crop of the resized `src`, mapped through `lut[channel][value]` into
    /// planar (channel, row, column) f32: the resize and CLIP's normalisation in one pass.
    ///
    /// Panics if `src` is not `width × height × 3` bytes.
    pub fn run_planar(&self, src: &[u8], lut: &[[f32; 256]; 3]) -> Vec<f32> {
        assert_eq!(src.len(), self.width * self.height * 3, "input size");
        let plane = self.crop_w * self.crop_h;
        let mut out = vec![0f32; 3 * plane];
        let (r, rest) = out.split_at_mut(plane);
        let (g, b) = rest.split_at_mut(plane);
        let w = self.crop_w;
        self.resize(src, |y, row| {
            let (r, g, b) = (
                &mut r[y * w..(y + 1) * w],
                &mut g[y * w..(y + 1) * w],
                &mut b[y * w..(y + 1) * w],
            );
            for (x, p) in row.chunks_exact(3).enumerate() {
                r[x] = lut[0][usize::from(p[0])];
                g[x] = lut[1][usize::from(p[1])];
                b[x] = lut[2][usize::from(p[2])];
            }
        });
        out
    }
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
    size: (usize, usize),
    out: (usize, usize),
    crop: (usize, usize, usize, usize),
) -> Vec<u8> {
    ResizeCrop::new(size, out, crop).run(src)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The straightforward two-pass implementation: each pass over the whole
    /// image, one tap at a time, in Pillow 13's order, then the crop.
    fn reference(
        src: &[u8],
        (width, height): (usize, usize),
        (out_w, out_h): (usize, usize),
        (cx, cy, cw, ch): (usize, usize, usize, usize),
    ) -> Vec<u8> {
        // One pass along `axis` (0: horizontal) of a `w × h` image to `n` pixels.
        let pass = |img: &[u8], (w, h): (usize, usize), axis: usize, n: usize| -> Vec<u8> {
            let (in_size, ow, oh) = if axis == 0 { (w, n, h) } else { (h, w, n) };
            let c = coeffs(in_size, n, 0..n);
            let mut out = Vec::with_capacity(ow * oh * 3);
            for y in 0..oh {
                for x in 0..ow {
                    let (min, k) = c.taps(if axis == 0 { x } else { y });
                    for chan in 0..3 {
                        let mut acc = HALF;
                        for (t, &wt) in k.iter().enumerate() {
                            let (sx, sy) = if axis == 0 {
                                (min + t, y)
                            } else {
                                (x, min + t)
                            };
                            acc += i32::from(img[(sy * w + sx) * 3 + chan]) * wt;
                        }
                        out.push(clip8(acc));
                    }
                }
            }
            out
        };
        let mut img = src.to_vec();
        let mut size = (width, height);
        let order = if vertical_first((width, height), (out_w, out_h)) {
            [1, 0]
        } else {
            [0, 1]
        };
        for axis in order {
            if axis == 0 && out_w != width {
                img = pass(&img, size, 0, out_w);
                size.0 = out_w;
            } else if axis == 1 && out_h != height {
                img = pass(&img, size, 1, out_h);
                size.1 = out_h;
            }
        }
        (cy..cy + ch)
            .flat_map(|y| img[(y * out_w + cx) * 3..(y * out_w + cx + cw) * 3].to_vec())
            .collect()
    }

    fn pattern(w: usize, h: usize, seed: usize) -> Vec<u8> {
        (0..w * h * 3)
            .map(|i| ((i.wrapping_mul(2_654_435_761) >> 7) ^ (i / 3 % w * seed)) as u8)
            .collect()
    }

    #[test]
    fn fast_path_equals_the_reference_on_many_sizes() {
        // Down- and upscaling, wide and tall, crops at the edges and inside, unchanged sides.
        let cases = [
            ((1280, 720), (398, 224), (87, 0, 224, 224)),
            ((720, 1280), (224, 398), (0, 87, 224, 224)),
            ((100, 60), (373, 224), (74, 0, 224, 224)),
            ((450, 655), (224, 326), (0, 51, 224, 224)),
            ((37, 23), (15, 11), (0, 0, 15, 11)),
            ((37, 23), (15, 11), (6, 4, 9, 7)),
            ((224, 300), (224, 300), (0, 38, 224, 224)),
            ((300, 224), (300, 224), (38, 0, 224, 224)),
            ((5, 3), (224, 224), (0, 0, 224, 224)),
            ((1, 1), (224, 224), (0, 0, 224, 224)),
            // Tall: the vertical pass first, crops inside and at the edges.
            ((227, 1000), (224, 986), (0, 381, 224, 224)),
            ((226, 500), (224, 495), (0, 136, 224, 224)),
            ((240, 1900), (224, 1773), (0, 0, 224, 224)),
            ((240, 1900), (224, 1773), (0, 1549, 224, 224)),
            ((61, 300), (23, 113), (5, 40, 11, 50)),
            ((226, 453), (224, 448), (0, 112, 224, 224)),
            ((226, 452), (224, 448), (0, 112, 224, 224)),
            ((1000, 227), (986, 224), (381, 0, 224, 224)),
        ];
        for (k, (size, out, crop)) in cases.into_iter().enumerate() {
            let src = pattern(size.0, size.1, k + 3);
            assert_eq!(
                resize_crop_rgb8(&src, size, out, crop),
                reference(&src, size, out, crop),
                "{size:?} -> {out:?}, crop {crop:?}"
            );
        }
    }

    #[test]
    fn pass_order_follows_pillow_13() {
        // Height shrinks by more than twice the width's shrink: vertical first.
        assert!(vertical_first((227, 1000), (224, 986)));
        assert!(vertical_first((226, 453), (224, 448)));
        assert!(vertical_first((100, 60), (100, 30)));
        assert!(vertical_first((100, 60), (120, 30)));
        // Exactly twice, less, growing height, and wide images: horizontal first.
        assert!(!vertical_first((226, 452), (224, 448)));
        assert!(!vertical_first((720, 1280), (224, 398)));
        assert!(!vertical_first((1000, 227), (986, 224)));
        assert!(!vertical_first((100, 347), (224, 777)));
        assert!(!vertical_first((5, 3), (224, 224)));
    }

    #[test]
    fn pass_order_shows_in_the_result() {
        // Noise, so the two orders' roundings differ; the plan must take Pillow's.
        let (size, out, crop) = ((227, 1000), (224, 986), (0, 381, 224, 224));
        let src = pattern(size.0, size.1, 5);
        let plan = ResizeCrop::new(size, out, crop);
        assert!(plan.vertical_first);
        let mut horizontal_first = plan.clone();
        horizontal_first.vertical_first = false;
        horizontal_first.cols = Some(coeffs(size.0, out.0, crop.0..crop.0 + crop.2));
        assert_ne!(horizontal_first.run(&src), plan.run(&src));
        assert_eq!(plan.run(&src), reference(&src, size, out, crop));
    }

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
        let c = coeffs(655, 224, 0..224);
        for (xx, &(_, count)) in c.bounds.iter().enumerate() {
            let s: i64 = c.weights[xx * c.ksize..xx * c.ksize + count]
                .iter()
                .map(|&w| i64::from(w))
                .sum();
            assert!((s - (1 << PRECISION_BITS)).abs() < 8, "{xx}: {s}");
        }
    }
}
