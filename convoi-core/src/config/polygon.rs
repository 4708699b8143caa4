//! What makes a polygon of a config unusable: a repeated corner, edges that
//! cross, no area. Checked in that order, so that each gets its own message
//! (a bow tie has no net area, but what is wrong with it is the crossing).

/// Smallest area a polygon must enclose, m² (a 1 cm × 1 cm square).
pub const MIN_AREA: f64 = 1e-4;

/// Twice the signed area (shoelace).
fn twice_area(p: &[[f64; 2]]) -> f64 {
    (0..p.len())
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether segments ab and cd cross or touch.
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    ((d1 > 0.0) != (d2 > 0.0)
        && (d3 > 0.0) != (d4 > 0.0)
        && d1 != 0.0
        && d2 != 0.0
        && d3 != 0.0
        && d4 != 0.0)
        || (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// What is wrong with the polygon `p` (corners in order, finite), if anything.
pub fn polygon_problem(p: &[[f64; 2]]) -> Option<String> {
    if p.len() < 3 {
        return Some(format!(
            "has {} points: a polygon needs at least 3",
            p.len()
        ));
    }
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if (p[i][0] - p[j][0]).hypot(p[i][1] - p[j][1]) < 1e-9 {
                return Some(format!("point {j} repeats point {i} ({:?})", p[i]));
            }
        }
    }
    let n = p.len();
    for i in 0..n {
        for j in i + 1..n {
            // Neighbouring edges share a corner; they do not count.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if segments_meet(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]) {
                return Some(format!(
                    "crosses itself (edge {i}–{} meets edge {j}–{}): list the corners in order around the outline",
                    (i + 1) % n,
                    (j + 1) % n
                ));
            }
        }
    }
    let area = twice_area(p).abs() / 2.0;
    if area < MIN_AREA {
        return Some(format!(
            "encloses {area:.2e} m², less than {MIN_AREA} m² (its points lie on a line)"
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_defect_gets_its_own_message() {
        assert_eq!(
            polygon_problem(&[[0.3, 0.2], [-0.3, 0.2], [-0.3, -0.2], [0.3, -0.2]]),
            None
        );
        let zero = polygon_problem(&[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]).unwrap();
        assert!(zero.contains("point 1 repeats point 0"), "{zero}");
        let line = polygon_problem(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).unwrap();
        // Collinear: the edge 1–2 and 2–0 overlap, which is a crossing too.
        assert!(
            line.contains("crosses itself") || line.contains("lie on a line"),
            "{line}"
        );
        let bow = polygon_problem(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]).unwrap();
        assert!(bow.contains("crosses itself"), "{bow}");
        let tiny = polygon_problem(&[[0.0, 0.0], [0.001, 0.0], [0.0, 0.001]]).unwrap();
        assert!(tiny.contains("less than"), "{tiny}");
        assert!(
            polygon_problem(&[[0.0, 0.0], [1.0, 0.0]])
                .unwrap()
                .contains("at least 3")
        );
    }
}
