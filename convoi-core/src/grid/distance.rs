//! Exact Euclidean distance transform of a binary grid
//! (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions",
//! 2012): a linear two-sweep pass along one axis, then the lower envelope of
//! parabolas along the other. O(w·h), no allocation after construction.

/// Marks "no obstacle" in the result.
const NONE: u32 = u32::MAX;
/// Marks "no obstacle in this column" in the first pass; any value ≥ FAR means that.
const FAR: u32 = 1 << 30;

/// Reusable scratch space for the transform of a `w × h` grid.
#[derive(Debug, Clone)]
pub struct DistanceTransform {
    w: usize,
    h: usize,
    /// First pass: distance along one axis to the nearest obstacle on the same line.
    first: Vec<u32>,
    /// Result: squared distance in cells, `u32::MAX` when there is no obstacle.
    squared: Vec<u32>,
    /// The occupancy transposed (when the first pass runs along rows).
    occupied_t: Vec<u8>,
    /// The result transposed (when the first pass runs along rows).
    squared_t: Vec<u32>,
    /// Its distances in metres, before transposing back.
    metres_t: Vec<f32>,
    /// Lower-envelope parabolas of one line: (vertex q, f(q) + q², f(q)).
    envelope: Vec<(i64, i64, i64)>,
    /// Left boundaries of the envelope parabolas as exact rationals.
    boundary: Vec<(i64, i64)>,
    /// Which grid lines hold an obstacle (scratch for choosing the pass order).
    any_in_column: Vec<u8>,
    /// Whether the last run went along rows first (results in `squared_t`).
    transposed: bool,
}

impl DistanceTransform {
    /// Scratch space for a `w × h` grid stored row-major (`index = y · w + x`).
    pub fn new(w: usize, h: usize) -> Self {
        let long = w.max(h).max(1);
        Self {
            w,
            h,
            first: vec![FAR; w * h],
            squared: vec![NONE; w * h],
            occupied_t: vec![0; w * h],
            squared_t: vec![NONE; w * h],
            metres_t: vec![f32::INFINITY; w * h],
            envelope: vec![(0, 0, 0); long],
            boundary: vec![(0, 1); long],
            any_in_column: vec![0; w],
            transposed: false,
        }
    }

    /// Squared distance (cells²) of cell (x, y) in the last
    /// [`compute`](Self::compute); `u32::MAX` where the grid holds no obstacle.
    pub fn squared_at(&self, x: usize, y: usize) -> u32 {
        if self.transposed {
            self.squared_t[x * self.h + y]
        } else {
            self.squared[y * self.w + x]
        }
    }

    /// Computes, for every cell, the distance to the nearest cell with
    /// `occupied != 0`, multiplied by `scale` (the resolution, for metres),
    /// into `out` (`f32::INFINITY` when there is no obstacle).
    ///
    /// The second pass costs one parabola per line of the first pass that
    /// holds an obstacle, so the first pass runs along the axis with fewer
    /// such lines (in a corridor, along the walls).
    ///
    /// `occupied` and `out` must have `w · h` elements; otherwise `out` is
    /// left untouched.
    pub fn compute(&mut self, occupied: &[u8], scale: f32, out: &mut [f32]) {
        let (w, h) = (self.w, self.h);
        if occupied.len() != w * h || out.len() != w * h || w == 0 {
            debug_assert!(
                false,
                "distance transform buffer sizes do not match the grid"
            );
            return;
        }
        self.any_in_column.fill(0);
        let mut rows_with = 0;
        for row in occupied.chunks_exact(w) {
            let mut any = 0;
            for (a, &o) in self.any_in_column.iter_mut().zip(row) {
                *a |= o;
                any |= o;
            }
            rows_with += usize::from(any != 0);
        }
        let columns_with = self.any_in_column.iter().filter(|&&a| a != 0).count();
        self.transposed = columns_with > rows_with;
        if self.transposed {
            transpose(occupied, w, h, &mut self.occupied_t);
            columns_then_rows(
                &self.occupied_t,
                h,
                w,
                &mut self.first,
                &mut self.squared_t,
                &mut self.envelope,
                &mut self.boundary,
            );
            // Square roots where the data is contiguous (vectorises), then transpose back.
            for (o, &sq) in self.metres_t.iter_mut().zip(self.squared_t.iter()) {
                *o = metres(sq, scale);
            }
            transpose(&self.metres_t, h, w, out);
        } else {
            columns_then_rows(
                occupied,
                w,
                h,
                &mut self.first,
                &mut self.squared,
                &mut self.envelope,
                &mut self.boundary,
            );
            for (o, &sq) in out.iter_mut().zip(self.squared.iter()) {
                *o = metres(sq, scale);
            }
        }
    }
}

/// √sq · scale, or infinity for `NONE`.
#[inline]
fn metres(sq: u32, scale: f32) -> f32 {
    // Through i32: squared distances stay far below 2³¹, and the signed
    // conversion is one instruction where the unsigned one is not.
    let d = (sq as i32 as f32).sqrt() * scale;
    if sq == NONE { f32::INFINITY } else { d }
}

/// `out[x · h + y] = input[y · w + x]`: the `w × h` grid as an `h × w` grid.
fn transpose<T: Copy>(input: &[T], w: usize, h: usize, out: &mut [T]) {
    // 8 × 8 blocks: each block reads 8 rows and writes 8 rows, all in cache.
    const B: usize = 8;
    for y0 in (0..h).step_by(B) {
        let y1 = (y0 + B).min(h);
        for x0 in (0..w).step_by(B) {
            let x1 = (x0 + B).min(w);
            for x in x0..x1 {
                let column = &mut out[x * h + y0..x * h + y1];
                for (o, y) in column.iter_mut().zip(y0..y1) {
                    *o = input[y * w + x];
                }
            }
        }
    }
}

/// The exact EDT of a row-major `w × h` grid into `squared` (cells²).
fn columns_then_rows(
    occupied: &[u8],
    w: usize,
    h: usize,
    first: &mut [u32],
    squared: &mut [u32],
    env: &mut [(i64, i64, i64)],
    bnd: &mut [(i64, i64)],
) {
    // "No obstacle" is FAR, large enough that adding up to h keeps it ≥ FAR.
    for (c, &o) in first[..w].iter_mut().zip(&occupied[..w]) {
        *c = if o != 0 { 0 } else { FAR };
    }
    for y in 1..h {
        let (prev, cur) = first[(y - 1) * w..(y + 1) * w].split_at_mut(w);
        let occ = &occupied[y * w..(y + 1) * w];
        for ((c, &p), &o) in cur.iter_mut().zip(prev.iter()).zip(occ) {
            *c = if o != 0 { 0 } else { p + 1 };
        }
    }
    for y in (0..h.saturating_sub(1)).rev() {
        let (cur, next) = first[y * w..(y + 2) * w].split_at_mut(w);
        for (c, &b) in cur.iter_mut().zip(next.iter()) {
            *c = (*c).min(b + 1);
        }
    }
    for (line, out) in first.chunks_exact(w).zip(squared.chunks_exact_mut(w)) {
        envelope(line, out, env, bnd);
    }
}

/// Second pass on one line: `out[p] = min_q (p − q)² + line[q]²` (squared
/// distance), or `NONE` when the line has no finite value.
fn envelope(line: &[u32], out: &mut [u32], env: &mut [(i64, i64, i64)], bnd: &mut [(i64, i64)]) {
    // Parabola q is f(q) + (p − q)² with f(q) = line[q]²; two parabolas v < q meet at
    // s = (H(q) − H(v)) / (2(q − v)) with H(q) = f(q) + q². Boundaries are kept as exact
    // rationals (numerator, positive denominator) so no division is needed, and the
    // envelope stores H and f so the loop has no dependent loads.
    let mut k: usize = 0; // index of the last parabola in the envelope
    let mut count = 0usize;
    for (q, &g) in line.iter().enumerate() {
        if g >= FAR {
            continue;
        }
        let q = q as i64;
        let f = (g as i64) * (g as i64);
        let hq = f + q * q;
        if count == 0 {
            env[0] = (q, hq, f);
            count = 1;
            continue;
        }
        let (mut num, mut den);
        loop {
            let (v, hv, _) = env[k];
            num = hq - hv;
            den = 2 * (q - v);
            // Pop parabola k while the new one already wins at its left boundary.
            if k > 0 {
                let (bn, bd) = bnd[k];
                if num * bd <= bn * den {
                    k -= 1;
                    continue;
                }
            }
            break;
        }
        k += 1;
        env[k] = (q, hq, f);
        bnd[k] = (num, den);
        count = k + 1;
    }
    if count == 0 {
        out.fill(NONE);
        return;
    }
    let mut k = 0;
    let (mut v, _, mut f) = env[0];
    let mut next = if count > 1 { bnd[1] } else { (i64::MAX, 1) };
    for (p, o) in out.iter_mut().enumerate() {
        let p = p as i64;
        // Advance while the next boundary lies left of p: num / den < p.
        while next.0 < p * next.1 {
            k += 1;
            (v, _, f) = env[k];
            next = if k + 1 < count {
                bnd[k + 1]
            } else {
                (i64::MAX, 1)
            };
        }
        *o = ((p - v) * (p - v) + f) as u32;
    }
}

/// Reference O((w·h)²) squared distance transform, for tests.
pub fn squared_distance_transform_brute_force(occupied: &[u8], w: usize, h: usize) -> Vec<u32> {
    let obstacles: Vec<(i64, i64)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| occupied[y * w + x] != 0)
        .map(|(x, y)| (x as i64, y as i64))
        .collect();
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x as i64, y as i64)))
        .map(|(x, y)| {
            obstacles
                .iter()
                .map(|&(ox, oy)| ((x - ox).pow(2) + (y - oy).pow(2)) as u32)
                .min()
                .unwrap_or(NONE)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn run(occ: &[u8], w: usize, h: usize) -> Vec<u32> {
        let mut dt = DistanceTransform::new(w, h);
        let mut out = vec![0.0; w * h];
        dt.compute(occ, 1.0, &mut out);
        let sq: Vec<u32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| dt.squared_at(x, y))
            .collect();
        for (o, &sq) in out.iter().zip(&sq) {
            if sq == NONE {
                assert!(o.is_infinite());
            } else {
                assert!((o - (sq as f32).sqrt()).abs() < 1e-4);
            }
        }
        sq
    }

    #[test]
    fn single_obstacle_gives_euclidean_distance() {
        let (w, h) = (7, 5);
        let mut occ = vec![0u8; w * h];
        occ[2 * w + 3] = 1;
        let sq = run(&occ, w, h);
        assert_eq!(sq[2 * w + 3], 0);
        assert_eq!(sq[0], 9 + 4);
        assert_eq!(sq[4 * w + 6], 9 + 4);
    }

    #[test]
    fn both_pass_orders_agree_with_brute_force() {
        // Rows of walls (first pass along rows) and columns of walls (down columns).
        let (w, h) = (30, 20);
        for horizontal in [true, false] {
            let mut occ = vec![0u8; w * h];
            for i in 0..w.min(h) * 3 {
                let (x, y) = if horizontal {
                    (i % w, 5 + 9 * (i / w))
                } else {
                    (3 + 11 * (i / h), i % h)
                };
                if x < w && y < h {
                    occ[y * w + x] = 1;
                }
            }
            occ[7 * w + 13] = 1;
            assert_eq!(
                run(&occ, w, h),
                squared_distance_transform_brute_force(&occ, w, h)
            );
        }
    }

    #[test]
    fn empty_grid_is_infinite() {
        let sq = run(&[0; 12], 4, 3);
        assert!(sq.iter().all(|&s| s == NONE));
    }

    proptest! {
        #[test]
        fn matches_brute_force_on_random_grids(
            w in 1usize..24,
            h in 1usize..24,
            density in 0.0f64..0.3,
            seed in any::<u64>(),
        ) {
            // A small deterministic generator so the grid depends on the seed only.
            let mut state = seed | 1;
            let occ: Vec<u8> = (0..w * h).map(|_| {
                state ^= state << 13; state ^= state >> 7; state ^= state << 17;
                u8::from((state % 10_000) as f64 / 10_000.0 < density)
            }).collect();
            prop_assert_eq!(run(&occ, w, h), squared_distance_transform_brute_force(&occ, w, h));
        }
    }
}
