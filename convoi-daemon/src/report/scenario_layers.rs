//! What a top-down plot of a scenario draws under and beside the driven
//! paths: its terrain, obstacles, walls, painted lines, people and signs as
//! filled regions, its behaviour regions as outlines, and the walkers' tracks.

use super::plot::{Region, Series};
use convoi_sim::{Arrow, BehaviourKind, Scenario, Terrain};

/// The scenario's terrain and obstacles as plot polygons, in map colours.
pub fn scenario_regions(scenario: &Scenario) -> Vec<Region> {
    let terrain = |t: Terrain| match t {
        Terrain::IndoorFloor => (236, 230, 214),
        Terrain::Sidewalk => (212, 212, 212),
        Terrain::Grass => (178, 214, 150),
        Terrain::Gravel => (214, 196, 160),
        Terrain::Road => (120, 120, 128),
        Terrain::Crosswalk => (245, 245, 245),
    };
    let mut out: Vec<Region> = scenario
        .regions()
        .iter()
        .map(|r| Region {
            polygon: r.polygon.points().to_vec(),
            color: terrain(r.terrain),
        })
        .collect();
    out.extend(scenario.obstacles().iter().map(|o| Region {
        polygon: o.polygon.points().to_vec(),
        color: (o.color[0], o.color[1], o.color[2]),
    }));
    // Walls as thin quadrilaterals.
    for w in scenario.walls() {
        for seg in w.points.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            out.push(Region {
                polygon: band(a, b, 0.05),
                color: (60, 60, 60),
            });
        }
    }
    // Painted lines (crosswalk stripes, kerbs), dashed as painted.
    for line in scenario.lines() {
        let color = (line.color[0], line.color[1], line.color[2]);
        for seg in line.points.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let length = (b.0 - a.0).hypot(b.1 - a.1);
            let (dash, gap) = if line.dash > 0.0 {
                (line.dash, line.gap)
            } else {
                (length, 0.0)
            };
            let mut s0 = 0.0;
            while s0 < length && dash > 0.0 {
                let s1 = (s0 + dash).min(length);
                let at = |s: f64| {
                    (
                        a.0 + (b.0 - a.0) * s / length,
                        a.1 + (b.1 - a.1) * s / length,
                    )
                };
                out.push(Region {
                    polygon: band(at(s0), at(s1), 0.5 * line.width),
                    color,
                });
                s0 = s1 + gap.max(0.0);
            }
        }
    }
    // People standing in groups, and where each walker starts.
    for g in scenario.groups() {
        for &m in &g.members {
            out.push(Region {
                polygon: disc(m, g.radius),
                color: (230, 120, 20),
            });
        }
    }
    for w in scenario.walkers() {
        if let Some(&p) = w.path.first() {
            out.push(Region {
                polygon: disc(p, w.radius),
                color: (w.color[0], w.color[1], w.color[2]),
            });
        }
    }
    // Detour signs: an orange panel seen from above, with a tick on the arrow's side.
    for sign in scenario.signs() {
        let (c, s) = (sign.facing.cos(), sign.facing.sin());
        let half = 0.5 * sign.width;
        let (left, right) = (
            (sign.position.0 - s * half, sign.position.1 + c * half),
            (sign.position.0 + s * half, sign.position.1 - c * half),
        );
        out.push(Region {
            polygon: band(left, right, 0.06),
            color: (245, 130, 0),
        });
        // Seen from the front (facing the panel), the viewer's left is the panel's right.
        let tip = match sign.arrow {
            Arrow::Left => right,
            Arrow::Right => left,
        };
        out.push(Region {
            polygon: disc(tip, 0.12),
            color: (245, 130, 0),
        });
    }
    out
}

/// The scenario's behaviour regions as closed dashed outlines: preferred
/// ground in green, forbidden ground in red (one legend row each).
pub fn behaviour_outlines(scenario: &Scenario) -> Vec<Series> {
    let mut labelled = [false, false];
    scenario
        .behaviour_regions()
        .iter()
        .map(|b| {
            let (k, label, color) = match b.kind {
                BehaviourKind::Preferred => (0, "preferred ground (the rules)", (120, 170, 40)),
                BehaviourKind::Forbidden => (1, "forbidden ground (the rules)", (190, 40, 150)),
            };
            let mut points = b.polygon.points().to_vec();
            if let Some(&first) = points.first() {
                points.push(first);
            }
            let label = if labelled[k] {
                String::new()
            } else {
                labelled[k] = true;
                label.to_string()
            };
            Series {
                label,
                color,
                points,
                dashed: true,
            }
        })
        .collect()
}

/// The walkers' tracks as dashed lines (where the moving people go).
pub fn walker_tracks(scenario: &Scenario) -> Vec<Series> {
    scenario
        .walkers()
        .iter()
        .enumerate()
        .map(|(i, w)| Series {
            label: if i == 0 {
                "pedestrian tracks".into()
            } else {
                String::new()
            },
            color: (w.color[0], w.color[1], w.color[2]),
            points: w.path.clone(),
            dashed: true,
        })
        .collect()
}

/// The quadrilateral of a band `half_width` either side of segment a–b.
fn band(a: (f64, f64), b: (f64, f64), half_width: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let n = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / n * half_width, dx / n * half_width);
    vec![
        (a.0 + nx, a.1 + ny),
        (b.0 + nx, b.1 + ny),
        (b.0 - nx, b.1 - ny),
        (a.0 - nx, a.1 - ny),
    ]
}

/// A disc of radius `r` around `c` as a 16-gon.
fn disc(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..16)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_band_lies_half_its_width_either_side_of_the_segment() {
        let b = band((0.0, 0.0), (2.0, 0.0), 0.5);
        assert_eq!(b, vec![(0.0, 0.5), (2.0, 0.5), (2.0, -0.5), (0.0, -0.5)]);
    }

    #[test]
    fn a_disc_is_sixteen_points_on_its_circle() {
        let d = disc((1.0, -1.0), 0.25);
        assert_eq!(d.len(), 16);
        for (x, y) in d {
            assert!(((x - 1.0).hypot(y + 1.0) - 0.25).abs() < 1e-12);
        }
    }
}
