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
//!   (checked every [`BLOCK`] points read), instead of each rollout at its first;
//! - where the row has no coordinate exactly 0, the floor is the nearest
//!   integer of `x · scale + half − ½`, which needs fewer operations;
//! - the minimum is taken of the distances, and the inflation radius
//!   subtracted once per lane (`d − r` rounds monotonically in d);
//! - points that cannot change a decision are not read: the obstacle term
//!   only sees a least clearance below the clearance cap, and a point whose
//!   distance lies far enough above the cap vouches, by the distance field's
//!   Lipschitz bound, for the points after it within that margin ([`Skip`],
//!   sphere tracing on the distance field). A lane's least clearance may then
//!   come out larger than the true one, but only where both are at or above
//!   the cap, where the obstacle term is 0 either way.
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
    /// Per lane: the least clearance of its points (≤ 0: blocked), exact
    /// where it is below the skip threshold ([`Skip`]).
    least: Vec<f32>,
    /// Per lane: 1 / (metres between two of its points), or +∞ for a lane
    /// whose result is never used (padding, v = 0, the slow path), which so
    /// never holds a skip back.
    inv_step: Vec<f32>,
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
        skip: Skip,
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
        let used = vs.len() + usize::from(floor_v.is_some());
        self.inv_step.clear();
        self.inv_step
            .extend(
                self.scales
                    .iter()
                    .zip(&self.fast)
                    .enumerate()
                    .map(|(i, (&s, &fast))| {
                        let step = (s.abs() * g.resolution() * skip.step_time) as f32;
                        if i < used && fast && step > 0.0 {
                            1.0 / step
                        } else {
                            f32::INFINITY
                        }
                    }),
            );
        // A lane whose result is never used (padding, v = 0) computes its
        // cells at a stand-in scale: at 0 every point would sit on a cell
        // edge and be looked up the slow way.
        let stand_in = self
            .scales_f32
            .iter()
            .copied()
            .find(|&s| s != 0.0)
            .unwrap_or(1.0);
        for (sf, &inv) in self.scales_f32.iter_mut().zip(&self.inv_step) {
            if *sf == 0.0 && inv == f32::INFINITY {
                *sf = stand_in;
            }
        }
        self.cells.resize(self.lanes * row.len(), 0);
        let (h, stride, band) = (half as f32, n as f32, unsure_band(n));
        // A point with x or y exactly 0 (the straight row) lies on a cell
        // edge in f32 and in f64 alike: the careful pass tells those apart.
        if self.xs.iter().chain(&self.ys).any(|&c| c == 0.0) {
            for ((cells, &x), &y) in self
                .cells
                .chunks_exact_mut(self.lanes)
                .zip(&self.xs)
                .zip(&self.ys)
            {
                cell_indices_f32(cells, &self.scales_f32, x, y, h, stride, band);
            }
        } else {
            for ((cells, &x), &y) in self
                .cells
                .chunks_exact_mut(self.lanes)
                .zip(&self.xs)
                .zip(&self.ys)
            {
                cell_indices_f32_nonzero(cells, &self.scales_f32, x, y, h, stride, band);
            }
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
        // Skipping: a point k of a lane whose distance d lies well above
        // the threshold vouches for the next ⌊(d − threshold) / step⌋
        // points (the field is 1-Lipschitz between cell centres, and a
        // point is within half a cell diagonal of its centre: [`Skip`]).
        let threshold = skip.threshold(map) as f32;
        let len = row.len();
        for (g, least) in self.least.chunks_exact_mut(LANES).enumerate() {
            let inv_step: [f32; LANES] = std::array::from_fn(|q| self.inv_step[g * LANES + q]);
            // The slowest step: below this a point vouches for none after it.
            let room = inv_step.iter().fold(f32::INFINITY, |a, &b| a.min(b));
            let room = threshold + 1.0 / room;
            let mut acc = [f32::INFINITY; LANES];
            let mut k = 0;
            let mut visited = 0usize;
            while k < len {
                let cells = &self.cells[k * lanes + g * LANES..][..LANES];
                let mut d = [0.0f32; LANES];
                for (q, (dq, &i)) in d.iter_mut().zip(cells).enumerate() {
                    *dq = match distance.get(i as usize) {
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
                            iy.checked_mul(n)
                                .and_then(|i| i.checked_add(ix))
                                .and_then(|i| distance.get(i))
                                .copied()
                                .unwrap_or(f32::NEG_INFINITY)
                        }
                    };
                }
                for (m, &dq) in acc.iter_mut().zip(&d) {
                    // `if c < min`, as before: a NaN never becomes the
                    // minimum. A select, not a branch: a branch here is
                    // mispredicted whenever the minimum moves.
                    let t = *m;
                    *m = if dq < t { dq } else { t };
                }
                visited += 1;
                // Every lane of the group blocked: the rest changes nothing.
                if visited.is_multiple_of(BLOCK) && acc.iter().all(|&m| m <= r) {
                    break;
                }
                k += 1;
                // The cheap test first: the nearest lane too near to vouch
                // for even one point (NaN-safe: false).
                let nearest = d.iter().fold(f32::INFINITY, |a, &b| a.min(b));
                if nearest >= room {
                    let jump = d
                        .iter()
                        .zip(&inv_step)
                        .map(|(&dq, &inv)| {
                            if inv == f32::INFINITY {
                                f32::INFINITY
                            } else {
                                (dq - threshold) * inv
                            }
                        })
                        .fold(f32::INFINITY, f32::min)
                        .min(len as f32);
                    if jump >= 1.0 {
                        k += jump as usize;
                    }
                }
            }
            // The least distance less r: `d - r` rounds monotonically in d
            // (and is ≤ 0 exactly when d ≤ r), so this is the least of the
            // points' `d - r` bit for bit.
            for (l, &m) in least.iter_mut().zip(&acc) {
                *l = m - r;
            }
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

/// What lets the scan skip points exactly: the obstacle term only sees a
/// rollout's least clearance below the clearance cap, so points certainly
/// farther than that from every obstacle need not be read.
#[derive(Debug, Clone, Copy)]
pub(super) struct Skip {
    /// The obstacle term's clearance cap (metres): a least clearance at or
    /// above it scores 0, whatever it is.
    pub(super) clearance_cap: f64,
    /// Seconds between two points of a rollout (Δt / substeps): at speed v
    /// they are at most |v| times this apart along the arc.
    pub(super) step_time: f64,
}

impl Skip {
    /// The distance (metres, as the field holds it) at or above which a
    /// point cannot change a decision, less what one point may vouch for
    /// another: a point at distance d vouches for the points within
    /// `d − threshold` metres along the arc after it.
    ///
    /// The distance field is the distance between cell centres to the
    /// nearest obstacle cell: 1-Lipschitz in the centre. Two points s metres
    /// apart have cells whose centres are at most s + res·√2 apart, so the
    /// later one's distance is at least d − s − res·√2 (less f32 rounding,
    /// a few 10⁻⁶ m at 10 m). Skipped points therefore have a distance of
    /// at least cap + r + 1 mm, a clearance above the cap: the least
    /// clearance found may be larger than the true one only where both are
    /// at or above the cap, and a skipped point is never in an inflated
    /// cell (blocked). A NaN or infinite cap skips nothing.
    fn threshold(&self, map: &LocalMap) -> f64 {
        let t = self.clearance_cap
            + map.inflation_radius()
            + map.geometry().resolution() * std::f64::consts::SQRT_2
            + 2e-3;
        if t.is_finite() { t } else { f64::INFINITY }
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

/// [`cell_indices_f32`] for points with x ≠ 0 and y ≠ 0 and lanes with a
/// scale ≠ 0 (the products are never exactly 0), in fewer operations: the
/// nearest integer to `x · scale + half − ½` is the floor of
/// `x · scale + half` unless that value lies within `band` of an integer,
/// which is then marked [`UNSURE`] as there.
#[inline(always)]
fn cell_indices_f32_nonzero(
    cells: &mut [u32],
    scales: &[f32],
    x: f32,
    y: f32,
    h: f32,
    stride: f32,
    band: f32,
) {
    // half − ½ is exact in f32 (half is an integer below 2²²).
    let h = h - 0.5;
    let edge = 0.5 - band;
    for (c, &s) in cells.iter_mut().zip(scales) {
        let (qx, qy) = (x * s + h, y * s + h);
        let rx = (qx + MAGIC) - MAGIC;
        let ry = (qy + MAGIC) - MAGIC;
        // |q − round(q)| ≥ ½ − band: the true value may lie within band of
        // the integer between, where the f64 floor may fall either side.
        let unsure = ((qx - rx).abs() >= edge) | ((qy - ry).abs() >= edge);
        let i = ((ry * stride + rx) + MAGIC).to_bits() & 0x7F_FFFF;
        *c = if unsure { UNSURE } else { i };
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
