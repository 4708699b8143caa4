//! Exact Euclidean distance transform of a binary grid
//! (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions",
//! 2012): a linear two-sweep pass along one axis, then the lower envelope of
//! parabolas along the other. O(w·h), no allocation after construction.
//!
//! Both pass orders read and write the grid in its own row-major order and
//! finish each output row while it is in cache (its square roots, and the
//! inflation where asked): the only grid-sized buffers are the occupancy
//! read and the distances written (and, down the columns, the first pass).

/// Marks "no obstacle" in the second pass.
const NONE: u32 = u32::MAX;
/// Marks "no obstacle on this line" in the first pass; any value ≥ FAR means that.
const FAR: u32 = 1 << 30;
/// Squared distances below this are integers f32 holds exactly.
const EXACT_F32: usize = 1 << 24;

/// Reusable scratch space for the transform of a `w × h` grid.
#[derive(Debug, Clone)]
pub struct DistanceTransform {
    w: usize,
    h: usize,
    /// First pass: distance along one axis to the nearest obstacle on the
    /// same line (down the columns: the whole grid; along the rows: only the
    /// rows that hold an obstacle, one after the other).
    first: Vec<u32>,
    /// One output row's squared distances (cells²), `NONE` where there is no obstacle.
    row: Vec<u32>,
    /// Lower-envelope parabolas of one line: (vertex q, f(q) + q², f(q)).
    envelope: Vec<(i64, i64, i64)>,
    /// Left boundaries of the envelope parabolas as exact rationals.
    boundary: Vec<(i64, i64)>,
    /// Which columns hold an obstacle (scratch for choosing the pass order).
    any_in_column: Vec<u8>,
    /// The rows that hold an obstacle, in order (capacity `h`).
    obstacle_rows: Vec<usize>,
    /// Down-the-columns envelopes, column after column: each parabola's
    /// vertex row, f, and the last row it is the lowest at.
    column_parabolas: Vec<(f32, f32, i32)>,
    /// Where each row's switches start in `switches` (h + 1 offsets).
    switch_start: Vec<u32>,
    /// The columns whose lowest parabola changes at a row, row by row: the
    /// column and its new parabola (index into its `column_parabolas`).
    switches: Vec<(u32, u32)>,
    /// Per column, while sweeping the rows: the current parabola's vertex row.
    sweep_v: Vec<f32>,
    /// Per column, while sweeping the rows: the current parabola's f.
    sweep_f: Vec<f32>,
}

impl DistanceTransform {
    /// Scratch space for a `w × h` grid stored row-major (`index = y · w + x`).
    pub fn new(w: usize, h: usize) -> Self {
        let long = w.max(h).max(1);
        Self {
            w,
            h,
            first: vec![FAR; w * h],
            row: vec![NONE; w],
            envelope: vec![(0, 0, 0); long],
            boundary: vec![(0, 1); long],
            any_in_column: vec![0; w],
            obstacle_rows: Vec::with_capacity(h),
            column_parabolas: vec![(0.0, 0.0, 0); w * h],
            switch_start: vec![0; h + 1],
            switches: vec![(0, 0); w * h],
            sweep_v: vec![0.0; w],
            sweep_f: vec![0.0; w],
        }
    }

    /// Computes, for every cell, the distance to the nearest cell with
    /// `occupied != 0`, multiplied by `scale` (the resolution, for metres),
    /// into `out` (`f32::INFINITY` when there is no obstacle): `√sq · scale`
    /// in f32 of the exact squared distance `sq` in cells².
    ///
    /// The second pass costs one parabola per line of the first pass that
    /// holds an obstacle, so the first pass runs along the axis with fewer
    /// such lines (in a corridor, along the walls).
    ///
    /// `occupied` and `out` must have `w · h` elements; otherwise `out` is
    /// left untouched.
    pub fn compute(&mut self, occupied: &[u8], scale: f32, out: &mut [f32]) {
        self.run(occupied, scale, out, |_, _| {});
    }

    /// [`Self::compute`], and `inflated[i] = (out[i] <= radius)` for every
    /// cell, each row while it is in cache. `inflated` must have `w · h`
    /// elements too; otherwise neither is written.
    pub fn compute_and_inflate(
        &mut self,
        occupied: &[u8],
        scale: f32,
        radius: f32,
        out: &mut [f32],
        inflated: &mut [u8],
    ) {
        if inflated.len() != self.w * self.h {
            debug_assert!(false, "inflation buffer size does not match the grid");
            return;
        }
        let w = self.w;
        self.run(occupied, scale, out, |y, row| {
            for (inf, &d) in inflated[y * w..(y + 1) * w].iter_mut().zip(row) {
                *inf = u8::from(d <= radius);
            }
        });
    }

    /// The transform; `finish_row(y, row)` is called with each output row
    /// once it is written, in order.
    fn run(
        &mut self,
        occupied: &[u8],
        scale: f32,
        out: &mut [f32],
        finish_row: impl FnMut(usize, &[f32]),
    ) {
        let (w, h) = (self.w, self.h);
        if occupied.len() != w * h || out.len() != w * h || w == 0 {
            debug_assert!(
                false,
                "distance transform buffer sizes do not match the grid"
            );
            return;
        }
        self.any_in_column.fill(0);
        self.obstacle_rows.clear();
        for (y, row) in occupied.chunks_exact(w).enumerate() {
            let mut any = 0;
            for (a, &o) in self.any_in_column.iter_mut().zip(row) {
                *a |= o;
                any |= o;
            }
            if any != 0 {
                // At most h rows: within the capacity reserved in `new`.
                self.obstacle_rows.push(y);
            }
        }
        let columns_with = self.any_in_column.iter().filter(|&&a| a != 0).count();
        if columns_with > self.obstacle_rows.len() && w * w + h * h < EXACT_F32 {
            self.rows_then_columns(occupied, scale, out, finish_row);
        } else {
            self.columns_then_rows(occupied, scale, out, finish_row);
        }
    }

    /// The first pass down the columns (all of a row's cells at once), the
    /// second along each row.
    fn columns_then_rows(
        &mut self,
        occupied: &[u8],
        scale: f32,
        out: &mut [f32],
        mut finish_row: impl FnMut(usize, &[f32]),
    ) {
        let (w, h) = (self.w, self.h);
        let first = &mut self.first;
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
        for (y, (line, out_row)) in first
            .chunks_exact(w)
            .zip(out.chunks_exact_mut(w))
            .enumerate()
        {
            let sites = line
                .iter()
                .enumerate()
                .filter(|&(_, &g)| g < FAR)
                .map(|(q, &g)| (q, g));
            let count = lower_envelope(sites, &mut self.envelope, &mut self.boundary);
            write_envelope(count, &self.envelope, &self.boundary, &mut self.row);
            for (o, &sq) in out_row.iter_mut().zip(self.row.iter()) {
                *o = metres(sq, scale);
            }
            finish_row(y, out_row);
        }
    }

    /// The first pass along the rows that hold an obstacle (the others have
    /// no finite value), the lower envelopes down every column over those
    /// rows only, then a sweep over the rows that writes each row's cells
    /// from every column's current parabola, in f32 (exact: every squared
    /// distance is an integer below 2²⁴, [`EXACT_F32`]; its √ the same as
    /// [`metres`] takes).
    fn rows_then_columns(
        &mut self,
        occupied: &[u8],
        scale: f32,
        out: &mut [f32],
        mut finish_row: impl FnMut(usize, &[f32]),
    ) {
        let (w, h) = (self.w, self.h);
        let rows = &self.obstacle_rows;
        // Row i of `first` is grid row rows[i]: its distance along the row to its
        // nearest obstacle (finite: the row holds one).
        for (&y, line) in rows.iter().zip(self.first.chunks_exact_mut(w)) {
            let occ = &occupied[y * w..(y + 1) * w];
            let mut d = FAR;
            for (c, &o) in line.iter_mut().zip(occ) {
                d = if o != 0 { 0 } else { d + 1 };
                *c = d;
            }
            let mut d = FAR;
            for (c, &o) in line.iter_mut().zip(occ).rev() {
                d = if o != 0 { 0 } else { d + 1 };
                *c = (*c).min(d);
            }
        }
        let lines = &self.first[..rows.len() * w];
        let stride = rows.len();
        self.switch_start.fill(0);
        for (x, ((parabolas, sv), sf)) in self
            .column_parabolas
            .chunks_exact_mut(stride)
            .zip(self.sweep_v.iter_mut())
            .zip(self.sweep_f.iter_mut())
            .enumerate()
        {
            let sites = rows
                .iter()
                .zip(lines.chunks_exact(w))
                .map(|(&q, line)| (q, line[x]));
            let count = lower_envelope(sites, &mut self.envelope, &mut self.boundary);
            // The first parabola lowest at row 0 (those before it are lowest
            // at no row: their last rows are < 0, and the last rows ascend).
            let mut first = None;
            for (k, p) in parabolas[..count].iter_mut().enumerate() {
                let (v, _, f) = self.envelope[k];
                // Parabola k is the lowest up to the next one's left boundary
                // num / den (den > 0): rows p ≤ ⌊num / den⌋; the next one
                // takes over at the row after (counted when it is inside).
                let last = if k + 1 < count {
                    let (num, den) = self.boundary[k + 1];
                    num.div_euclid(den).clamp(-1, h as i64) as i32
                } else {
                    i32::MAX
                };
                *p = (v as f32, f as f32, last);
                if last >= 0 {
                    if first.is_none() {
                        first = Some(k);
                        (*sv, *sf) = (v as f32, f as f32);
                    }
                    if let Some(c) = last
                        .checked_add(1)
                        .and_then(|r| usize::try_from(r).ok())
                        .filter(|&r| r < h)
                        .and_then(|r| self.switch_start.get_mut(r + 1))
                    {
                        *c += 1;
                    }
                }
            }
        }
        // Counts into offsets, then every switch into its row's place.
        for r in 1..=h {
            self.switch_start[r] += self.switch_start[r - 1];
        }
        for (x, parabolas) in self
            .column_parabolas
            .chunks_exact(stride)
            .take(w)
            .enumerate()
        {
            for (k, &(_, _, last)) in parabolas.iter().enumerate() {
                // The column's last parabola ends its envelope.
                if last == i32::MAX {
                    break;
                }
                if last < 0 {
                    continue;
                }
                let r = (last + 1) as usize;
                if r >= h {
                    continue;
                }
                // switch_start[r] is row r's cursor: from the row's start
                // (the counts of the rows before it) to its end.
                let at = self.switch_start[r] as usize;
                if let Some(s) = self.switches.get_mut(at) {
                    *s = (x as u32, (k + 1) as u32);
                }
                self.switch_start[r] += 1;
            }
        }
        // Now switch_start[r] is where row r's switches end (the start of
        // row r + 1's): row r's are switch_start[r − 1]..switch_start[r].
        for (p, out_row) in out.chunks_exact_mut(w).enumerate() {
            let from = if p == 0 {
                0
            } else {
                self.switch_start[p - 1] as usize
            };
            let to = self.switch_start[p] as usize;
            for &(x, k) in &self.switches[from..to] {
                let (x, k) = (x as usize, k as usize);
                let (v, f, _) = self.column_parabolas[x * stride + k];
                self.sweep_v[x] = v;
                self.sweep_f[x] = f;
            }
            let pf = p as f32;
            for (o, (&v, &f)) in out_row
                .iter_mut()
                .zip(self.sweep_v.iter().zip(&self.sweep_f))
            {
                let d = pf - v;
                *o = (d * d + f).sqrt() * scale;
            }
            finish_row(p, out_row);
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

/// The lower envelope of the parabolas `(p − q)² + g²` of `sites` (q
/// ascending, g < FAR) into `env` and `bnd`; returns how many it has.
#[inline]
fn lower_envelope(
    sites: impl Iterator<Item = (usize, u32)>,
    env: &mut [(i64, i64, i64)],
    bnd: &mut [(i64, i64)],
) -> usize {
    // Parabola q is f(q) + (p − q)² with f(q) = g(q)²; two parabolas v < q meet at
    // s = (H(q) − H(v)) / (2(q − v)) with H(q) = f(q) + q². Boundaries are kept as exact
    // rationals (numerator, positive denominator) so no division is needed, and the
    // envelope stores H and f so the loop has no dependent loads.
    let mut k: usize = 0; // index of the last parabola in the envelope
    let mut count = 0usize;
    for (q, g) in sites {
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
    count
}

/// Second pass on one line: `out[p] = min_q (p − q)² + g(q)²` over the
/// envelope [`lower_envelope`] built (`count` parabolas), or `NONE`
/// everywhere when it has none.
#[inline]
fn write_envelope(count: usize, env: &[(i64, i64, i64)], bnd: &[(i64, i64)], out: &mut [u32]) {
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

    /// The squared distances (cells²) the transform found, read back from
    /// its output at scale 1 (exact for these small grids), after checking
    /// that every output is `metres` of them bit for bit, at scale 1 and at
    /// the grid's 0.05 m with the inflation.
    fn run(occ: &[u8], w: usize, h: usize) -> Vec<u32> {
        let mut dt = DistanceTransform::new(w, h);
        let mut out = vec![0.0; w * h];
        dt.compute(occ, 1.0, &mut out);
        let sq: Vec<u32> = out
            .iter()
            .map(|&o| {
                if o.is_infinite() {
                    NONE
                } else {
                    (o as f64 * o as f64).round() as u32
                }
            })
            .collect();
        for (o, &s) in out.iter().zip(&sq) {
            assert_eq!(o.to_bits(), metres(s, 1.0).to_bits());
        }
        let mut metric = vec![0.0; w * h];
        let mut inflated = vec![7u8; w * h];
        dt.compute_and_inflate(occ, 0.05, 0.12, &mut metric, &mut inflated);
        for ((o, &i), &s) in metric.iter().zip(&inflated).zip(&sq) {
            assert_eq!(o.to_bits(), metres(s, 0.05).to_bits());
            assert_eq!(i, u8::from(*o <= 0.12));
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
