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
    /// First pass: distance along y (rows) to the nearest obstacle in the same column.
    column: Vec<u32>,
    /// Result: squared distance in cells, `u32::MAX` when there is no obstacle.
    squared: Vec<u32>,
    /// Lower-envelope parabolas of one row: (vertex q, f(q) + q², f(q)).
    envelope: Vec<(i64, i64, i64)>,
    /// Left boundaries of the envelope parabolas as exact rationals (one row).
    boundary: Vec<(i64, i64)>,
}

impl DistanceTransform {
    /// Scratch space for a `w × h` grid stored row-major (`index = y · w + x`).
    pub fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            column: vec![FAR; w * h],
            squared: vec![NONE; w * h],
            envelope: vec![(0, 0, 0); w.max(1)],
            boundary: vec![(0, 1); w.max(1)],
        }
    }

    /// Squared distances (cells²) of the last [`compute`](Self::compute);
    /// `u32::MAX` where the grid holds no obstacle at all.
    pub fn squared(&self) -> &[u32] {
        &self.squared
    }

    /// Computes, for every cell, the distance to the nearest cell with
    /// `occupied != 0`, multiplied by `scale` (the resolution, for metres),
    /// into `out` (`f32::INFINITY` when there is no obstacle).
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
        // Pass 1, down the columns: forward sweep then backward sweep, a row at a time
        // so the inner loops run over contiguous memory and vectorise. "No obstacle"
        // is FAR, large enough that adding up to h keeps it ≥ FAR.
        for (c, &o) in self.column[..w].iter_mut().zip(&occupied[..w]) {
            *c = if o != 0 { 0 } else { FAR };
        }
        for y in 1..h {
            let (prev, cur) = self.column[(y - 1) * w..(y + 1) * w].split_at_mut(w);
            let occ = &occupied[y * w..(y + 1) * w];
            for ((c, &p), &o) in cur.iter_mut().zip(prev.iter()).zip(occ) {
                *c = if o != 0 { 0 } else { p + 1 };
            }
        }
        for y in (0..h.saturating_sub(1)).rev() {
            let (cur, next) = self.column[y * w..(y + 2) * w].split_at_mut(w);
            for (c, &b) in cur.iter_mut().zip(next.iter()) {
                *c = (*c).min(b + 1);
            }
        }
        // Pass 2, along each row: lower envelope of parabolas f(q) + (p − q)².
        for y in 0..h {
            self.row_envelope(y * w);
        }
        for (o, &sq) in out.iter_mut().zip(self.squared.iter()) {
            let d = (sq as f32).sqrt() * scale;
            *o = if sq == NONE { f32::INFINITY } else { d };
        }
    }

    fn row_envelope(&mut self, row: usize) {
        let w = self.w;
        let col = &self.column[row..row + w];
        let out = &mut self.squared[row..row + w];
        // Parabola q is f(q) + (p − q)² with f(q) = col[q]²; two parabolas v < q meet at
        // s = (H(q) − H(v)) / (2(q − v)) with H(q) = f(q) + q². Boundaries are kept as exact
        // rationals (numerator, positive denominator) so no division is needed.
        // The envelope stores (vertex, H(vertex), f(vertex)) to keep the loop free of
        // dependent loads.
        let env = &mut self.envelope;
        let bnd = &mut self.boundary;
        let mut k: usize = 0; // index of the last parabola in the envelope
        let mut count = 0usize;
        for (q, &g) in col.iter().enumerate() {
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
        for (o, &sq) in out.iter().zip(dt.squared()) {
            if sq == NONE {
                assert!(o.is_infinite());
            } else {
                assert!((o - (sq as f32).sqrt()).abs() < 1e-4);
            }
        }
        dt.squared().to_vec()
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
