//! Plain planar geometry on `(x, y)` tuples in metres: polygons, segments,
//! polylines and boxes. The lidar and collision queries use parry2d; this is
//! what scenario validation, the ground raster and the annotator need.

/// A point in the plane, metres.
pub type P2 = (f64, f64);

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: P2,
    /// Largest corner.
    pub max: P2,
}

impl Aabb {
    /// The box around `points` (`None` when there are none).
    pub fn around(points: impl IntoIterator<Item = P2>) -> Option<Aabb> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let mut b = Aabb {
            min: first,
            max: first,
        };
        for p in it {
            b.include(p);
        }
        Some(b)
    }

    /// Grows the box to hold `p`.
    pub fn include(&mut self, p: P2) {
        self.min = (self.min.0.min(p.0), self.min.1.min(p.1));
        self.max = (self.max.0.max(p.0), self.max.1.max(p.1));
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        let mut b = *self;
        b.include(other.min);
        b.include(other.max);
        b
    }

    /// The box grown by `m` on every side.
    pub fn grown(&self, m: f64) -> Aabb {
        Aabb {
            min: (self.min.0 - m, self.min.1 - m),
            max: (self.max.0 + m, self.max.1 + m),
        }
    }

    /// Whether `p` is inside (borders included).
    pub fn contains(&self, p: P2) -> bool {
        p.0 >= self.min.0 && p.0 <= self.max.0 && p.1 >= self.min.1 && p.1 <= self.max.1
    }

    /// Whether the two boxes overlap.
    pub fn overlaps(&self, o: &Aabb) -> bool {
        self.min.0 <= o.max.0
            && o.min.0 <= self.max.0
            && self.min.1 <= o.max.1
            && o.min.1 <= self.max.1
    }
}

/// A simple polygon (closed implicitly), with its bounding box.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    points: Vec<P2>,
    bbox: Aabb,
}

impl Polygon {
    /// A polygon through `points` (at least one point; validation checks the rest).
    pub fn new(points: Vec<P2>) -> Polygon {
        let bbox = Aabb::around(points.iter().copied()).unwrap_or(Aabb {
            min: (0.0, 0.0),
            max: (0.0, 0.0),
        });
        Polygon { points, bbox }
    }

    /// The vertices, in order.
    pub fn points(&self) -> &[P2] {
        &self.points
    }

    /// The bounding box.
    pub fn bbox(&self) -> Aabb {
        self.bbox
    }

    /// The edges `(a, b)`, the last one closing the polygon.
    pub fn edges(&self) -> impl Iterator<Item = (P2, P2)> + '_ {
        let n = self.points.len();
        (0..n).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }

    /// Signed area (positive counter-clockwise), m².
    pub fn signed_area(&self) -> f64 {
        0.5 * self
            .edges()
            .map(|(a, b)| a.0 * b.1 - b.0 * a.1)
            .sum::<f64>()
    }

    /// Whether `p` is inside (even–odd rule).
    pub fn contains(&self, p: P2) -> bool {
        if !self.bbox.contains(p) {
            return false;
        }
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.1 > p.1) != (b.1 > p.1) {
                let x = a.0 + (p.1 - a.1) / (b.1 - a.1) * (b.0 - a.0);
                if p.0 < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the polygon's boundary.
    pub fn boundary_distance(&self, p: P2) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether two edges that do not share a vertex cross each other.
    pub fn self_intersects(&self) -> bool {
        let e: Vec<_> = self.edges().collect();
        let n = e.len();
        for i in 0..n {
            for j in i + 1..n {
                if j == i + 1 || (i == 0 && j == n - 1) {
                    continue;
                }
                if segments_intersect(e[i].0, e[i].1, e[j].0, e[j].1) {
                    return true;
                }
            }
        }
        false
    }
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let (c, _) = closest_on_segment(p, a, b);
    (p.0 - c.0).hypot(p.1 - c.1)
}

/// The point of segment `a`–`b` closest to `p`, and its parameter in [0, 1].
pub fn closest_on_segment(p: P2, a: P2, b: P2) -> (P2, f64) {
    let (ex, ey) = (b.0 - a.0, b.1 - a.1);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * ex + (p.1 - a.1) * ey) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a.0 + t * ex, a.1 + t * ey), t)
}

fn orient(a: P2, b: P2, c: P2) -> f64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

/// Whether the closed segments `a`–`b` and `c`–`d` share a point.
pub fn segments_intersect(a: P2, b: P2, c: P2, d: P2) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: P2, q: P2, r: P2| {
        r.0 >= p.0.min(q.0) && r.0 <= p.0.max(q.0) && r.1 >= p.1.min(q.1) && r.1 <= p.1.max(q.1)
    };
    (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// Distance between the segments `a`–`b` and `c`–`d`.
pub fn segment_segment_distance(a: P2, b: P2, c: P2, d: P2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Whether segment `a`–`b` touches the box (Liang–Barsky clipping).
pub fn segment_intersects_box(a: P2, b: P2, bx: &Aabb) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = (b.0 - a.0, b.1 - a.1);
    for (p, q) in [
        (-d.0, a.0 - bx.min.0),
        (d.0, bx.max.0 - a.0),
        (-d.1, a.1 - bx.min.1),
        (d.1, bx.max.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Length of a polyline.
pub fn polyline_length(points: &[P2]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// The closest point of a polyline to `p`: `(distance, arc length at that point)`.
/// `(inf, 0)` for an empty polyline.
pub fn polyline_project(points: &[P2], p: P2) -> (f64, f64) {
    if points.len() == 1 {
        return ((p.0 - points[0].0).hypot(p.1 - points[0].1), 0.0);
    }
    let mut best = (f64::INFINITY, 0.0);
    let mut s = 0.0;
    for w in points.windows(2) {
        let len = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        let (c, t) = closest_on_segment(p, w[0], w[1]);
        let d = (p.0 - c.0).hypot(p.1 - c.1);
        if d < best.0 {
            best = (d, s + t * len);
        }
        s += len;
    }
    best
}

/// The point at arc length `s` along a polyline (clamped to its ends), and
/// the unit direction of the segment it lies on.
pub fn polyline_point_at(points: &[P2], s: f64) -> (P2, P2) {
    let mut rest = s.max(0.0);
    let mut dir = (1.0, 0.0);
    for w in points.windows(2) {
        let len = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        if len > 0.0 {
            dir = ((w[1].0 - w[0].0) / len, (w[1].1 - w[0].1) / len);
            if rest <= len {
                return ((w[0].0 + dir.0 * rest, w[0].1 + dir.1 * rest), dir);
            }
            rest -= len;
        }
    }
    (points.last().copied().unwrap_or((0.0, 0.0)), dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_basics() {
        let sq = Polygon::new(vec![(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]);
        assert!(sq.contains((1.0, 0.5)));
        assert!(!sq.contains((2.5, 0.5)));
        assert!((sq.signed_area() - 2.0).abs() < 1e-12);
        assert!((sq.boundary_distance((1.0, 0.5)) - 0.5).abs() < 1e-12);
        assert!(!sq.self_intersects());
        let bow = Polygon::new(vec![(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]);
        assert!(bow.self_intersects());
    }

    #[test]
    fn segments_and_boxes() {
        assert!(segments_intersect(
            (0.0, 0.0),
            (2.0, 2.0),
            (0.0, 2.0),
            (2.0, 0.0)
        ));
        assert!(!segments_intersect(
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 1.0),
            (1.0, 1.0)
        ));
        let b = Aabb {
            min: (0.0, 0.0),
            max: (1.0, 1.0),
        };
        assert!(segment_intersects_box((-1.0, 0.5), (2.0, 0.5), &b));
        assert!(segment_intersects_box((0.2, 0.2), (0.3, 0.3), &b));
        assert!(!segment_intersects_box((-1.0, 2.0), (2.0, 2.0), &b));
        let route = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0)];
        assert_eq!(polyline_length(&route), 7.0);
        let (d, s) = polyline_project(&route, (5.0, 1.0));
        assert!((d - 1.0).abs() < 1e-12 && (s - 5.0).abs() < 1e-12);
        let (p, dir) = polyline_point_at(&route, 5.5);
        assert_eq!((p, dir), ((4.0, 1.5), (0.0, 1.0)));
    }
}
