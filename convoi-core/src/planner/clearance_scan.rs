//! The planner's inner loop: the least clearance along every rollout of one
//! angular sample, read from the distance field.
//!
//! The same cells and the same f32 values as the pre-#25 loop
//! ([`reference_dwa`](super::reference_dwa)), so the same decisions bit for
//! bit (`tests/dwa_equality.rs`), computed differently:
//! - all linear samples of one ω at once, four lanes side by side, so that
//!   the cell-index arithmetic vectorises (the old `f64 as i32` cast, with its
//!   saturation fix-ups, does not);
//! - that arithmetic in f32, with the floor taken by the 2²³ rounding trick.
//!   Where the f32 value lies within a proven rounding bound of an integer
//!   (about 2·10⁻⁴ of a cell on a 200-cell grid) the point is marked unsure
//!   and looked up with the old f64 cast: elsewhere both floors agree;
//! - the minimum as a select (minss), not a branch that mispredicts whenever
//!   the minimum moves; the minimum of f32 values does not depend on the
//!   order they are taken in;
//! - a group of four lanes stops once all of them touch an inflated cell
//!   (checked every [`BLOCK`] points), instead of each rollout at its first.
//!
//! Rollouts that come within a cell of the grid's edge keep the old
//! per-point lookup.

use crate::grid::LocalMap;

/// Points read between two checks whether a group of lanes is blocked.
const BLOCK: usize = 8;

/// Lanes side by side: one f32 vector on SSE2 or NEON.
const LANES: usize = 4;

/// One angular sample's rollouts at every linear sample (and at the obstacle
/// term's floor speed): their cell indices, computed for all of them at
/// once, lanes side by side (`cells[k · lanes + i]` is point k of lane i).
#[derive(Debug, Clone, Default)]
pub(super) struct RowScan {
    xs: Vec<f32>,
    ys: Vec<f32>,
    /// Per lane: v / resolution in f64 (the old cast's factor) and in f32.
    scales: Vec<f64>,
    scales_f32: Vec<f32>,
    /// Per lane: whether the old fast path applies (the rollout stays a
    /// cell inside the grid) and the f32 pass may be used.
    fast: Vec<bool>,
    cells: Vec<u32>,
    /// Per lane: the least clearance of its points (≤ 0: blocked).
    least: Vec<f32>,
    lanes: usize,
    /// The lane of the floor speed.
    floor_lane: usize,
}

/// What one rollout's scan found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Scan {
    /// Every point is outside the inflated cells; the least clearance.
    Free(f64),
    /// Some point lies in an inflated cell.
    Blocked,
}

impl RowScan {
    /// Room for `linear_samples` lanes (plus the floor speed's) of rows of
    /// `len` points: after this, [`Self::load`] allocates nothing.
    pub(super) fn reserve(&mut self, linear_samples: usize, len: usize) {
        let lanes = (linear_samples + 1).next_multiple_of(LANES);
        self.xs.reserve(len);
        self.ys.reserve(len);
        self.scales.reserve(lanes);
        self.scales_f32.reserve(lanes);
        self.fast.reserve(lanes);
        self.cells.reserve(lanes * len);
        self.least.reserve(lanes);
    }

    /// Computes the cells of `row` (unit-speed points of one ω, the largest
    /// |x| or |y| among them `reach`) at every speed of `vs` and at
    /// `floor_v`, on `map`.
    pub(super) fn load(
        &mut self,
        map: &LocalMap,
        row: &[(f64, f64)],
        reach: f64,
        vs: &[f64],
        floor_v: Option<f64>,
    ) {
        let g = map.geometry();
        let n = g.n();
        let half = (n / 2) as f64;
        self.xs.clear();
        self.ys.clear();
        self.xs.extend(row.iter().map(|p| p.0 as f32));
        self.ys.extend(row.iter().map(|p| p.1 as f32));
        self.floor_lane = vs.len();
        self.lanes = (vs.len() + usize::from(floor_v.is_some())).next_multiple_of(LANES);
        self.scales.clear();
        self.scales.extend(vs.iter().map(|&v| v / g.resolution()));
        self.scales.extend(floor_v.map(|v| v / g.resolution()));
        self.scales.resize(self.lanes, 0.0);
        self.scales_f32.clear();
        self.scales_f32
            .extend(self.scales.iter().map(|&s| s as f32));
        self.fast.clear();
        // The old fast path's condition: the whole rollout is at least one
        // cell inside the grid, so every point maps to a valid cell.
        self.fast.extend(
            self.scales
                .iter()
                .map(|&s| (reach * s.abs()) < half - 1.0 && n <= MAX_F32_GRID),
        );
        self.cells.resize(self.lanes * row.len(), 0);
        let (h, stride, band) = (half as f32, n as f32, unsure_band(n));
        for ((cells, &x), &y) in self
            .cells
            .chunks_exact_mut(self.lanes)
            .zip(&self.xs)
            .zip(&self.ys)
        {
            cell_indices_f32(cells, &self.scales_f32, x, y, h, stride, band);
        }
        // Every lane's least clearance, all lanes a point at a time: the
        // reads are independent of each other. A lane whose point is in an
        // inflated cell holds a value ≤ 0 from then on; once every lane
        // does, the rest cannot change a decision.
        let r = map.inflation_radius() as f32;
        let distance = map.distance();
        self.least.clear();
        self.least.resize(self.lanes, f32::INFINITY);
        let lanes = self.lanes;
        for (g, least) in self.least.chunks_exact_mut(LANES).enumerate() {
            let mut acc = [f32::INFINITY; LANES];
            for (k, cells) in self.cells.chunks_exact(lanes).enumerate() {
                for (q, (m, &i)) in acc.iter_mut().zip(&cells[g * LANES..][..LANES]).enumerate() {
                    let d = match distance.get(i as usize) {
                        Some(&d) => d,
                        // `UNSURE` (out of range): a point the f32 pass could
                        // not tell, looked up with the old f64 cast. In range
                        // on fast lanes (the check above); elsewhere a miss
                        // reads as blocked and is never used.
                        None => {
                            let (x, y) = row[k];
                            let scale = self.scales[g * LANES + q];
                            let ix = (x * scale + half) as i32 as usize;
                            let iy = (y * scale + half) as i32 as usize;
                            distance
                                .get(iy * n + ix)
                                .copied()
                                .unwrap_or(f32::NEG_INFINITY)
                        }
                    };
                    let c = d - r;
                    // `if c < min`, as before: a NaN never becomes the
                    // minimum. A select, not a branch: a branch here is
                    // mispredicted whenever the minimum moves.
                    let t = *m;
                    *m = if c < t { c } else { t };
                }
                // Every lane of the group blocked: the rest changes nothing.
                if k % BLOCK == BLOCK - 1 && acc.iter().all(|&m| m <= 0.0) {
                    break;
                }
            }
            least.copy_from_slice(&acc);
        }
    }

    /// The least clearance along the rollout of lane `i` (`vs[i]`), or
    /// [`Scan::Blocked`]: the old `min_clearance`.
    #[inline]
    pub(super) fn min_clearance(
        &self,
        map: &LocalMap,
        row: &[(f64, f64)],
        i: usize,
        v: f64,
    ) -> Scan {
        if v == 0.0 {
            // Standing still: every point is the robot's own position.
            let c = map.clearance(0.0, 0.0);
            return if c > 0.0 {
                Scan::Free(c)
            } else {
                Scan::Blocked
            };
        }
        let min = if self.fast[i] {
            self.least[i]
        } else {
            slow_min(map, row, v)
        };
        if min > 0.0 {
            Scan::Free(min as f64)
        } else {
            Scan::Blocked
        }
    }

    /// The least clearance along the rollout at the floor speed `floor_v`
    /// (as given to [`Self::load`]), 0 where it enters an inflated cell:
    /// the old `arc_clearance`.
    #[inline]
    pub(super) fn floor_clearance(&self, map: &LocalMap, row: &[(f64, f64)], floor_v: f64) -> f64 {
        let min = if self.fast[self.floor_lane] {
            self.least[self.floor_lane]
        } else {
            slow_min(map, row, floor_v)
        };
        f64::from(min.max(0.0))
    }
}

/// Grids up to this many cells a side use the f32 pass: its rounding
/// bound ([`unsure_band`]) stays far below half a cell and every index is
/// an integer f32 holds exactly (n² < 2²³).
const MAX_F32_GRID: usize = 2048;

/// Marks a point whose cell the f32 pass leaves to the f64 cast.
const UNSURE: u32 = u32::MAX;

/// How far (in cells) the f32 value of `x · scale + half` can be from the
/// f64 one the old cast truncated, with room to spare: each of the f32
/// conversions of x and scale, the product and the sum rounds by at most
/// half an f32 ulp of a value below n, 2⁻²⁴·n each.
#[inline(always)]
fn unsure_band(n: usize) -> f32 {
    16.0 * n as f32 / (1u32 << 24) as f32 + 1e-6
}

/// The row-major cell index of the point `(x, y) · scale + half` for every
/// lane's `scale` (coordinates in 1..n−1 where the lane is fast, `n` ≤
/// [`MAX_F32_GRID`]): `iy · n + ix` with the old signed casts
/// `ix = (x · scale + half) as i32` in f64, or [`UNSURE`] where the f32
/// value used here lies so close to an integer (within `band`,
/// [`unsure_band`]) that the f64 one could be on its other side. The
/// compiler vectorises this loop across lanes (it does not vectorise the
/// saturating cast).
#[inline(always)]
fn cell_indices_f32(
    cells: &mut [u32],
    scales: &[f32],
    x: f32,
    y: f32,
    h: f32,
    stride: f32,
    band: f32,
) {
    for (c, &s) in cells.iter_mut().zip(scales) {
        let (px, py) = (x * s, y * s);
        let (fx, ux) = floor_f32(px + h, band);
        let (fy, uy) = floor_f32(py + h, band);
        // A product that is 0 in f32 (x or the scale 0: the straight row, a
        // standing lane) leaves exactly `half` in f64 as well: sure.
        let (ux, uy) = (ux & (px != 0.0), uy & (py != 0.0));
        // An integer below 2²³: exact in f32, and in the low mantissa bits
        // once 2²³ is added.
        let i = ((fy * stride + fx) + MAGIC).to_bits() & 0x7F_FFFF;
        *c = if ux | uy { UNSURE } else { i };
    }
}

/// The floor of `x` (0 ≤ x < 2²²) and whether `x` lies within `band` of an
/// integer: round to the nearest integer by adding and removing 2²³, then
/// step down if that went up.
#[inline(always)]
fn floor_f32(x: f32, band: f32) -> (f32, bool) {
    let r = (x + MAGIC) - MAGIC;
    let d = x - r;
    let floor = if d < 0.0 { r - 1.0 } else { r };
    (floor, d.abs() < band)
}

/// 2²³: adding it to a non-negative f32 below 2²² leaves the nearest
/// integer in the low mantissa bits.
const MAGIC: f32 = 8_388_608.0;

/// The old slow path: per-point lookups that treat points outside the grid
/// as free. The least clearance, stopping at the first blocked point.
fn slow_min(map: &LocalMap, row: &[(f64, f64)], v: f64) -> f32 {
    let mut min = f32::INFINITY;
    for &(gx, gy) in row {
        let c = map.clearance(v * gx, v * gy) as f32;
        min = min.min(c);
        if c <= 0.0 {
            break;
        }
    }
    min
}
