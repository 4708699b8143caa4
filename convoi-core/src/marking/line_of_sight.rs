//! Eq. 2: the segment L_ij from the robot to a candidate must cross no
//! (inflated) obstacle cell. Exact cell traversal (Amanatides & Woo, 1987).

use crate::grid::LocalMap;

/// What the segment from the robot to a point crosses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sight {
    /// Every cell on the segment is free, and the point lies inside the grid.
    Clear,
    /// Every cell on the segment inside the grid is free, and the point itself
    /// lies beyond the grid, where the scan's beams (not the grid) show the
    /// rest of the segment free.
    ClearToGridEdge,
    /// The first inflated obstacle cell on the segment.
    Blocked {
        /// Its cell (ix, iy).
        cell: (usize, usize),
    },
    /// No obstacle cell is in the way, but part of the segment lies where the
    /// scan saw nothing: behind a return (beyond the grid, where the grid
    /// cannot show it), along an invalid beam, or outside the scanner's field
    /// of view. Unknown space is not free.
    Unknown,
}

/// Whether the segment to a point may be driven: clear, to the grid's edge or beyond it.
pub fn is_clear(sight: Sight) -> bool {
    matches!(sight, Sight::Clear | Sight::ClearToGridEdge)
}

/// Eq. 2 with unknown space: [`grid_sight`] on the grid's cells, then the
/// whole segment against the scan's beams (when the map was built from a
/// scan), which is what covers the part beyond the grid and the directions
/// the scan has no valid reading for.
pub fn line_of_sight(map: &LocalMap, x: f64, y: f64) -> Sight {
    let sight = grid_sight(map, x, y);
    if matches!(sight, Sight::Blocked { .. }) {
        return sight;
    }
    let step = map.geometry().resolution();
    if map
        .beams()
        .segment_known_free(x, y, step, map.inflation_radius())
    {
        sight
    } else {
        Sight::Unknown
    }
}

/// Walks every cell the segment from the robot (0, 0) to robot-frame point
/// (x, y) passes through. Inflated cells within the inflation radius of the
/// robot itself are skipped: they are what the robot is already touching, and
/// the planner, not marking, deals with them. Looks at the grid only: never
/// [`Sight::Unknown`].
pub fn grid_sight(map: &LocalMap, x: f64, y: f64) -> Sight {
    let g = map.geometry();
    let n = g.n() as i64;
    let res = g.resolution();
    let half = (g.n() / 2) as f64;
    // Continuous cell coordinates: the robot sits at (n/2, n/2).
    let (sx, sy) = (half, half);
    let (ex, ey) = (x / res + half, y / res + half);
    let (dx, dy) = (ex - sx, ey - sy);
    let (mut ix, mut iy) = (sx.floor() as i64, sy.floor() as i64);
    let (end_x, end_y) = (ex.floor(), ey.floor());
    let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
    let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
    let t_delta_x = if dx != 0.0 {
        (1.0 / dx).abs()
    } else {
        f64::INFINITY
    };
    let t_delta_y = if dy != 0.0 {
        (1.0 / dy).abs()
    } else {
        f64::INFINITY
    };
    let next_boundary = |s: f64, i: i64, step: i64| {
        if step > 0 {
            (i + 1) as f64 - s
        } else {
            s - i as f64
        }
    };
    let mut t_max_x = if dx != 0.0 {
        next_boundary(sx, ix, step_x) * t_delta_x
    } else {
        f64::INFINITY
    };
    let mut t_max_y = if dy != 0.0 {
        next_boundary(sy, iy, step_y) * t_delta_y
    } else {
        f64::INFINITY
    };
    let own = map.inflation_radius();
    // At most one step per cell crossed along each axis.
    let max_steps = (dx.abs().ceil() + dy.abs().ceil()) as usize + 2;
    for _ in 0..=max_steps {
        if ix < 0 || iy < 0 || ix >= n || iy >= n {
            return Sight::ClearToGridEdge;
        }
        let (cx, cy) = g.cell_center(ix as usize, iy as usize);
        if map.is_inflated_cell(ix as usize, iy as usize) && cx.hypot(cy) > own {
            return Sight::Blocked {
                cell: (ix as usize, iy as usize),
            };
        }
        if ix as f64 == end_x && iy as f64 == end_y {
            return Sight::Clear;
        }
        if t_max_x < t_max_y {
            if t_max_x > 1.0 {
                break;
            }
            ix += step_x;
            t_max_x += t_delta_x;
        } else {
            if t_max_y > 1.0 {
                break;
            }
            iy += step_y;
            t_max_y += t_delta_y;
        }
    }
    // Rounding left us next to the end cell: it was reached.
    if ix >= 0 && iy >= 0 && ix < n && iy < n {
        Sight::Clear
    } else {
        Sight::ClearToGridEdge
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(points: &[(f64, f64)]) -> LocalMap {
        crate::synthetic::point_map(points)
    }

    #[test]
    fn wall_blocks_what_is_behind_it() {
        let wall: Vec<_> = (0..41).map(|i| (2.0, -1.0 + 0.05 * i as f64)).collect();
        let m = map(&wall);
        assert!(matches!(line_of_sight(&m, 3.0, 0.0), Sight::Blocked { .. }));
        assert!(matches!(line_of_sight(&m, 3.0, 0.5), Sight::Blocked { .. }));
        assert_eq!(line_of_sight(&m, 1.5, 0.0), Sight::Clear);
        assert_eq!(line_of_sight(&m, 3.0, 3.0), Sight::Clear);
        assert_eq!(line_of_sight(&m, 0.0, -4.0), Sight::Clear);
        assert_eq!(line_of_sight(&m, -3.0, 0.0), Sight::Clear);
        assert_eq!(line_of_sight(&m, 7.5, 5.0), Sight::ClearToGridEdge);
        assert!(matches!(line_of_sight(&m, 9.0, 0.0), Sight::Blocked { .. }));
    }

    #[test]
    fn traversal_visits_every_crossed_cell() {
        // A single obstacle cell the segment only clips at its corner region.
        let m = map(&[(1.0, 0.5)]);
        // Inflated disc of 0.2 m around (1.025, 0.525): a line through it is blocked.
        assert!(matches!(line_of_sight(&m, 2.0, 1.0), Sight::Blocked { .. }));
        assert_eq!(line_of_sight(&m, 2.0, -1.0), Sight::Clear);
        // Diagonals, axis-aligned, and a zero-length segment terminate.
        assert_eq!(line_of_sight(&m, 0.0, 0.0), Sight::Clear);
        assert_eq!(line_of_sight(&m, -4.9, -4.9), Sight::Clear);
    }
}
