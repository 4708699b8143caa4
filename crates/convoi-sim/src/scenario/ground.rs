//! A coarse raster over the scenario that answers "which region, and which
//! painted line, is under this point" with one array read for most points:
//! cells inside a single region store it; only cells that a region border
//! crosses keep a short list of regions to test exactly.

use super::{Obstacle, PaintedLine, Region, Wall};
use crate::geometry::{Aabb, P2, point_segment_distance, segment_intersects_box};

/// Raster cell edge, metres.
const CELL: f64 = 0.25;
/// Most cells along one side (bounds beyond this get coarser cells).
const MAX_SIDE: usize = 1024;

#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    /// Start of this cell's region candidates in `region_lists` (top region first).
    regions: u32,
    /// Number of candidates; 0: no region here.
    n_regions: u16,
    /// The single candidate covers the whole cell: no polygon test needed.
    uniform: bool,
    /// Start of the painted-line segments near this cell in `line_lists`.
    lines: u32,
    /// Number of those segments.
    n_lines: u16,
}

/// One straight piece of a painted line.
#[derive(Debug, Clone, Copy)]
struct LineSegment {
    line: u16,
    a: P2,
    b: P2,
    /// Arc length along the line at `a`, for dashes.
    s0: f64,
}

/// The region and line raster of a scenario.
#[derive(Debug, Clone)]
pub struct GroundIndex {
    bounds: Aabb,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Cell>,
    region_lists: Vec<u16>,
    line_lists: Vec<u16>,
    segments: Vec<LineSegment>,
}

impl GroundIndex {
    /// Builds the raster; the bounds also cover walls and obstacles (for the map).
    pub(crate) fn build(
        regions: &[Region],
        walls: &[Wall],
        obstacles: &[Obstacle],
        lines: &[PaintedLine],
    ) -> GroundIndex {
        let mut bounds = regions
            .iter()
            .map(|r| r.polygon.bbox())
            .reduce(|a, b| a.union(&b))
            .unwrap_or(Aabb {
                min: (-1.0, -1.0),
                max: (1.0, 1.0),
            });
        for w in walls {
            for &p in &w.points {
                bounds.include(p);
            }
        }
        for o in obstacles {
            bounds = bounds.union(&o.polygon.bbox());
        }
        let (w, h) = (bounds.max.0 - bounds.min.0, bounds.max.1 - bounds.min.1);
        let cell = CELL.max(w.max(h) / MAX_SIDE as f64);
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);

        let mut segments = Vec::new();
        for (li, l) in lines.iter().enumerate() {
            let mut s0 = 0.0;
            for wnd in l.points.windows(2) {
                segments.push(LineSegment {
                    line: li as u16,
                    a: wnd[0],
                    b: wnd[1],
                    s0,
                });
                s0 += (wnd[1].0 - wnd[0].0).hypot(wnd[1].1 - wnd[0].1);
            }
        }

        let mut cells = vec![Cell::default(); nx * ny];
        let mut region_lists = Vec::new();
        let mut line_lists = Vec::new();
        for iy in 0..ny {
            for ix in 0..nx {
                let bx = Aabb {
                    min: (
                        bounds.min.0 + ix as f64 * cell,
                        bounds.min.1 + iy as f64 * cell,
                    ),
                    max: (
                        bounds.min.0 + (ix + 1) as f64 * cell,
                        bounds.min.1 + (iy + 1) as f64 * cell,
                    ),
                };
                let centre = (0.5 * (bx.min.0 + bx.max.0), 0.5 * (bx.min.1 + bx.max.1));
                let c = &mut cells[iy * nx + ix];
                c.regions = region_lists.len() as u32;
                // Top region first; stop at the first one that covers the cell.
                for (ri, r) in regions.iter().enumerate().rev() {
                    if !r.polygon.bbox().overlaps(&bx) {
                        continue;
                    }
                    let crossed = r
                        .polygon
                        .edges()
                        .any(|(a, b)| segment_intersects_box(a, b, &bx));
                    if !crossed && !r.polygon.contains(centre) {
                        continue;
                    }
                    region_lists.push(ri as u16);
                    c.n_regions += 1;
                    if !crossed {
                        c.uniform = c.n_regions == 1;
                        break;
                    }
                }
                c.lines = line_lists.len() as u32;
                for (si, s) in segments.iter().enumerate() {
                    let half = 0.5 * lines[s.line as usize].width;
                    if segment_intersects_box(s.a, s.b, &bx.grown(half)) {
                        line_lists.push(si as u16);
                        c.n_lines += 1;
                    }
                }
            }
        }
        GroundIndex {
            bounds,
            cell,
            nx,
            ny,
            cells,
            region_lists,
            line_lists,
            segments,
        }
    }

    /// The box the raster covers.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    #[inline]
    fn cell_at(&self, p: P2) -> Option<&Cell> {
        let fx = (p.0 - self.bounds.min.0) / self.cell;
        let fy = (p.1 - self.bounds.min.1) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        if ix >= self.nx || iy >= self.ny {
            return None;
        }
        Some(&self.cells[iy * self.nx + ix])
    }

    /// The topmost region and the painted line under `p`, with one cell lookup.
    #[inline]
    pub fn lookup(
        &self,
        regions: &[Region],
        lines: &[PaintedLine],
        p: P2,
    ) -> (Option<usize>, Option<usize>) {
        let Some(c) = self.cell_at(p) else {
            return (None, None);
        };
        let line = if c.n_lines == 0 {
            None
        } else {
            self.line_in(c, lines, p)
        };
        (self.region_in(c, regions, p), line)
    }

    #[inline]
    fn region_in(&self, c: &Cell, regions: &[Region], p: P2) -> Option<usize> {
        let list =
            &self.region_lists[c.regions as usize..c.regions as usize + c.n_regions as usize];
        if c.uniform {
            return list.first().map(|&r| r as usize);
        }
        list.iter()
            .map(|&r| r as usize)
            .find(|&r| regions[r].polygon.contains(p))
    }

    /// Index of the topmost region containing `p`.
    pub fn region_at(&self, regions: &[Region], p: P2) -> Option<usize> {
        let c = self.cell_at(p)?;
        self.region_in(c, regions, p)
    }

    /// Index of the painted line under `p` (the last listed wins), honouring dashes.
    pub fn line_at(&self, lines: &[PaintedLine], p: P2) -> Option<usize> {
        let c = self.cell_at(p)?;
        self.line_in(c, lines, p)
    }

    fn line_in(&self, c: &Cell, lines: &[PaintedLine], p: P2) -> Option<usize> {
        let list = &self.line_lists[c.lines as usize..c.lines as usize + c.n_lines as usize];
        let mut found = None;
        for &si in list {
            let s = &self.segments[si as usize];
            let l = &lines[s.line as usize];
            if point_segment_distance(p, s.a, s.b) > 0.5 * l.width {
                continue;
            }
            if l.dash > 0.0 {
                let (_, t) = crate::geometry::closest_on_segment(p, s.a, s.b);
                let len = (s.b.0 - s.a.0).hypot(s.b.1 - s.a.1);
                let arc = s.s0 + t * len;
                if arc.rem_euclid(l.dash + l.gap) >= l.dash {
                    continue;
                }
            }
            found = Some(s.line as usize);
        }
        found
    }
}
