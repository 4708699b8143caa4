//! From the file's structs to a [`Scenario`], collecting every problem with its key.

use super::file::{FileScenario, FileStart};
use super::{
    BehaviourKind, BehaviourRegion, GroundIndex, Group, Obstacle, PaintedLine, Polygon, Region,
    Scenario, Sign, Terrain, Walker, Wall,
};
use crate::error::ScenarioError;
use crate::geometry::P2;
use convoi_core::config::Problem;
use convoi_core::frames::{Pose2, wrap_angle};

/// Default of the top-level `unacceptable`.
const DEFAULT_UNACCEPTABLE: [Terrain; 3] = [Terrain::Grass, Terrain::Gravel, Terrain::Road];
/// Most regions, and most painted-line segments, in one scenario.
const MAX_ITEMS: usize = 10_000;
/// Most bodies (wall segments, obstacle and region polygon edges, people,
/// signs) in one scenario: every camera frame and lidar beam is tested
/// against each, so 200,000 walls rendered for 25 s a frame; at this bound a
/// frame stays well under a second.
const MAX_BODIES: usize = 2_000;
/// Largest coordinate accepted, metres.
const MAX_COORD: f64 = 1000.0;
/// Least clearance of the start and the reference route from walls, obstacles and groups, metres.
pub(crate) const MIN_ROUTE_CLEARANCE: f64 = 0.3;
/// How close the route must start at the start and end at the goal, metres.
const ROUTE_END_TOLERANCE: f64 = 0.5;
/// Unacceptable ground a route segment may cross (sampling at region borders), metres.
const ROUTE_UNACCEPTABLE_SLACK: f64 = 0.1;

#[derive(Default)]
struct Checker {
    problems: Vec<Problem>,
}

impl Checker {
    fn problem(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem {
            key: key.into(),
            message: message.into(),
        });
    }

    /// `value` must be finite and in `(lo, hi]` (`lo_incl`: `[lo, hi]`).
    fn range(&mut self, key: &str, value: f64, lo: f64, lo_incl: bool, hi: f64) -> f64 {
        let ok = value.is_finite() && (value > lo || (lo_incl && value == lo)) && value <= hi;
        if !ok {
            let l = if lo_incl { '[' } else { '(' };
            self.problem(
                key,
                format!("{value} is out of range: allowed {l}{lo}, {hi}]"),
            );
        }
        value
    }

    fn points(&mut self, key: &str, pts: &[[f64; 2]], min: usize) -> Vec<P2> {
        if pts.len() < min {
            self.problem(
                key,
                format!("has {} point(s): needs at least {min}", pts.len()),
            );
        }
        for (i, p) in pts.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORD) {
                self.problem(
                    format!("{key}[{i}]"),
                    format!("{p:?}: coordinates must be finite and within ±{MAX_COORD} m"),
                );
            }
        }
        pts.iter().map(|p| (p[0], p[1])).collect()
    }

    fn polygon(&mut self, key: &str, pts: &[[f64; 2]]) -> Polygon {
        let poly = Polygon::new(self.points(key, pts, 3));
        if pts.len() >= 3
            && poly
                .points()
                .iter()
                .all(|p| p.0.is_finite() && p.1.is_finite())
        {
            // The crossing first: a bow tie's lobes cancel, so it has no
            // net area, but what is wrong with it is the crossing.
            if let Some(why) = convoi_core::config::polygon::polygon_problem(pts) {
                self.problem(key, why);
            }
        }
        poly
    }
}

fn pose(s: &FileStart) -> Pose2 {
    Pose2::new(s.x, s.y, wrap_angle(s.yaw_deg.to_radians()))
}

/// Shirt colours for people without one.
const SHIRTS: [[u8; 3]; 6] = [
    [200, 60, 50],
    [50, 90, 170],
    [230, 180, 40],
    [70, 140, 80],
    [150, 70, 150],
    [230, 120, 40],
];

/// Checks everything and builds the scenario.
pub(crate) fn validate(raw: FileScenario) -> Result<Scenario, ScenarioError> {
    let mut k = Checker::default();
    let name = match raw.name.as_deref().map(str::trim) {
        None | Some("") => {
            k.problem(
                "name",
                "missing: give the scenario a name, e.g. name = \"corridor_right\"",
            );
            String::new()
        }
        Some(n) => {
            if !n
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                k.problem(
                    "name",
                    format!("\"{n}\": use letters, digits, '_' and '-' only"),
                );
            }
            n.to_string()
        }
    };
    let family = raw.family;
    if family.is_none() {
        k.problem(
            "family",
            "missing: one of corridor, people, terrain, crosswalk, detour",
        );
    }
    let start = match &raw.start {
        None => {
            k.problem("start", "missing: start = { x = …, y = …, yaw_deg = … }");
            Pose2::default()
        }
        Some(s) => {
            for (key, v) in [("start.x", s.x), ("start.y", s.y)] {
                k.range(key, v, -MAX_COORD, true, MAX_COORD);
            }
            k.range("start.yaw_deg", s.yaw_deg, -360.0, true, 360.0);
            pose(s)
        }
    };
    let goal = match &raw.goal {
        None => {
            k.problem("goal", "missing: goal = { x = …, y = … }");
            (0.0, 0.0)
        }
        Some(g) => {
            k.range("goal.x", g.x, -MAX_COORD, true, MAX_COORD);
            k.range("goal.y", g.y, -MAX_COORD, true, MAX_COORD);
            (g.x, g.y)
        }
    };
    let default_unacceptable = raw
        .unacceptable
        .clone()
        .unwrap_or_else(|| DEFAULT_UNACCEPTABLE.to_vec());

    // The ground raster indexes regions and line segments with 16 bits.
    if raw.region.len() > MAX_ITEMS {
        k.problem(
            "region",
            format!("has {} regions: at most {MAX_ITEMS}", raw.region.len()),
        );
    }
    let segments: usize = raw
        .line
        .iter()
        .map(|l| l.points.len().saturating_sub(1))
        .sum();
    if segments > MAX_ITEMS {
        k.problem(
            "line",
            format!("has {segments} line segments: at most {MAX_ITEMS}"),
        );
    }
    let edges = |polys: &mut dyn Iterator<Item = usize>| -> usize { polys.sum() };
    for (key, count) in [
        (
            "wall",
            edges(&mut raw.wall.iter().map(|w| w.points.len().saturating_sub(1))),
        ),
        (
            "obstacle",
            edges(&mut raw.obstacle.iter().map(|o| o.polygon.len())),
        ),
        (
            "region",
            edges(&mut raw.region.iter().map(|r| r.polygon.len())),
        ),
        (
            "walker and group",
            raw.walker.len() + raw.group.iter().map(|g| g.members.len()).sum::<usize>(),
        ),
        ("sign", raw.sign.len()),
    ] {
        if count > MAX_BODIES {
            let what = match key {
                "wall" => "wall segments",
                "obstacle" => "obstacle edges",
                "region" => "region edges",
                "sign" => "signs",
                _ => "people",
            };
            k.problem(
                key,
                format!(
                    "has {count} {what}: at most {MAX_BODIES} (each camera frame and lidar beam is tested against every one)"
                ),
            );
        }
    }
    if raw.region.is_empty() {
        k.problem(
            "region",
            "missing: at least one [[region]] of ground is needed",
        );
    }
    let regions: Vec<Region> = raw
        .region
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let key = format!("region[{i}]");
            let terrain = r.terrain.unwrap_or_else(|| {
                k.problem(
                    format!("{key}.terrain"),
                    "missing: one of indoor_floor, sidewalk, grass, gravel, road, crosswalk",
                );
                Terrain::IndoorFloor
            });
            let context = match r.context.as_deref().map(str::trim) {
                None | Some("") => {
                    k.problem(
                        format!("{key}.context"),
                        "missing: the context label of this region (a context of the catalogue, e.g. \"corridor\")",
                    );
                    String::new()
                }
                Some(c) => c.to_string(),
            };
            let crossing = r.crossing_deg.unwrap_or(90.0);
            k.range(&format!("{key}.crossing_deg"), crossing, -360.0, true, 360.0);
            Region {
                name: r.name.clone().unwrap_or_else(|| key.clone()),
                terrain,
                context,
                polygon: k.polygon(&format!("{key}.polygon"), &r.polygon),
                unacceptable: r
                    .unacceptable
                    .clone()
                    .unwrap_or_else(|| default_unacceptable.clone()),
                crossing: crossing.to_radians(),
            }
        })
        .collect();

    if raw.behaviour.len() > MAX_ITEMS {
        k.problem(
            "behaviour",
            format!(
                "has {} behaviour regions: at most {MAX_ITEMS}",
                raw.behaviour.len()
            ),
        );
    }
    let behaviour: Vec<BehaviourRegion> = raw
        .behaviour
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let key = format!("behaviour[{i}]");
            let kind = b.kind.unwrap_or_else(|| {
                k.problem(
                    format!("{key}.kind"),
                    "missing: \"preferred\" (where a careful person walks) or \"forbidden\" (where they do not)",
                );
                BehaviourKind::Preferred
            });
            BehaviourRegion {
                name: b.name.clone().unwrap_or_else(|| key.clone()),
                kind,
                polygon: k.polygon(&format!("{key}.polygon"), &b.polygon),
            }
        })
        .collect();

    let walls: Vec<Wall> = raw
        .wall
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let key = format!("wall[{i}]");
            Wall {
                points: k.points(&format!("{key}.points"), &w.points, 2),
                height: k.range(
                    &format!("{key}.height"),
                    w.height.unwrap_or(2.5),
                    0.0,
                    false,
                    20.0,
                ),
                color: w.color.unwrap_or([200, 194, 178]),
            }
        })
        .collect();

    let obstacles: Vec<Obstacle> = raw
        .obstacle
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let key = format!("obstacle[{i}]");
            Obstacle {
                name: o.name.clone().unwrap_or_else(|| key.clone()),
                polygon: k.polygon(&format!("{key}.polygon"), &o.polygon),
                height: k.range(
                    &format!("{key}.height"),
                    o.height.unwrap_or(1.0),
                    0.0,
                    false,
                    20.0,
                ),
                color: o.color.unwrap_or([125, 112, 96]),
                stripes: o.stripes,
            }
        })
        .collect();

    let walkers: Vec<Walker> = raw
        .walker
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let key = format!("walker[{i}]");
            let path = k.points(&format!("{key}.path"), &w.path, 2);
            let speed = match w.speed {
                Some(s) => k.range(&format!("{key}.speed"), s, 0.0, false, 3.0),
                None => {
                    k.problem(
                        format!("{key}.speed"),
                        "missing: walking speed in m/s, e.g. 0.8",
                    );
                    1.0
                }
            };
            Walker {
                path,
                speed,
                mode: w.mode,
                start_delay: k.range(
                    &format!("{key}.start_delay"),
                    w.start_delay,
                    0.0,
                    true,
                    3600.0,
                ),
                radius: k.range(
                    &format!("{key}.radius"),
                    w.radius.unwrap_or(0.25),
                    0.05,
                    true,
                    1.0,
                ),
                height: k.range(
                    &format!("{key}.height"),
                    w.height.unwrap_or(1.7),
                    0.3,
                    true,
                    2.5,
                ),
                color: w.color.unwrap_or(SHIRTS[i % SHIRTS.len()]),
                stop_for_robot: w.stop_for_robot.unwrap_or(true),
            }
        })
        .collect();

    let groups: Vec<Group> = raw
        .group
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let key = format!("group[{i}]");
            let members = k.points(&format!("{key}.members"), &g.members, 2);
            let radius = k.range(
                &format!("{key}.radius"),
                g.radius.unwrap_or(0.25),
                0.05,
                true,
                1.0,
            );
            for a in 0..members.len() {
                for b in a + 1..members.len() {
                    let d = (members[a].0 - members[b].0).hypot(members[a].1 - members[b].1);
                    if d < 2.0 * radius {
                        k.problem(
                            format!("{key}.members[{b}]"),
                            format!("overlaps members[{a}] ({d:.2} m apart, radius {radius} m)"),
                        );
                    }
                }
            }
            Group {
                members,
                radius,
                height: k.range(
                    &format!("{key}.height"),
                    g.height.unwrap_or(1.7),
                    0.3,
                    true,
                    2.5,
                ),
            }
        })
        .collect();

    let signs: Vec<Sign> = raw
        .sign
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let key = format!("sign[{i}]");
            let mut need = |field: &str, v: Option<f64>| {
                v.unwrap_or_else(|| {
                    k.problem(format!("{key}.{field}"), "missing");
                    0.0
                })
            };
            let (x, y, facing) = (
                need("x", s.x),
                need("y", s.y),
                need("facing_deg", s.facing_deg),
            );
            let arrow = s.arrow.unwrap_or_else(|| {
                k.problem(
                    format!("{key}.arrow"),
                    "missing: \"left\" or \"right\" (as seen facing the sign)",
                );
                super::Arrow::Left
            });
            k.range(&format!("{key}.x"), x, -MAX_COORD, true, MAX_COORD);
            k.range(&format!("{key}.y"), y, -MAX_COORD, true, MAX_COORD);
            k.range(&format!("{key}.facing_deg"), facing, -360.0, true, 360.0);
            Sign {
                position: (x, y),
                facing: wrap_angle(facing.to_radians()),
                arrow,
                width: k.range(
                    &format!("{key}.width"),
                    s.width.unwrap_or(0.9),
                    0.0,
                    false,
                    5.0,
                ),
                height: k.range(
                    &format!("{key}.height"),
                    s.height.unwrap_or(0.6),
                    0.0,
                    false,
                    5.0,
                ),
                bottom: k.range(
                    &format!("{key}.bottom"),
                    s.bottom.unwrap_or(1.0),
                    0.0,
                    true,
                    5.0,
                ),
            }
        })
        .collect();

    let lines: Vec<PaintedLine> = raw
        .line
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let key = format!("line[{i}]");
            let dash = k.range(&format!("{key}.dash"), l.dash, 0.0, true, 100.0);
            PaintedLine {
                points: k.points(&format!("{key}.points"), &l.points, 2),
                width: k.range(
                    &format!("{key}.width"),
                    l.width.unwrap_or(0.12),
                    0.0,
                    false,
                    5.0,
                ),
                color: l.color.unwrap_or([235, 235, 230]),
                dash,
                gap: k.range(
                    &format!("{key}.gap"),
                    l.gap.unwrap_or(dash),
                    0.0,
                    true,
                    100.0,
                ),
            }
        })
        .collect();

    let route: Vec<P2> = k.points("reference_route", &raw.reference_route, 2);
    let mut faults = Vec::new();
    for (i, f) in raw.faults.iter().enumerate() {
        match f.parse::<crate::faults::Fault>() {
            Ok(f) => faults.push(f),
            Err(e) => k.problem(format!("faults[{i}]"), e),
        }
    }
    if let Some(c) = raw.ceiling {
        k.range("ceiling", c, 0.5, true, 20.0);
    }

    if !k.problems.is_empty() {
        return Err(ScenarioError::invalid(k.problems));
    }

    let ground = GroundIndex::build(&regions, &walls, &obstacles, &lines);
    let scenario = Scenario {
        name,
        // Checked above.
        family: family.unwrap_or(super::Family::Corridor),
        description: raw.description.trim().to_string(),
        start,
        goal,
        route,
        regions,
        behaviour,
        walls,
        obstacles,
        walkers,
        groups,
        signs,
        lines,
        ceiling: raw.ceiling,
        faults,
        ground,
    };
    check_placement(&scenario, &mut k);
    if k.problems.is_empty() {
        Ok(scenario)
    } else {
        Err(ScenarioError::invalid(k.problems))
    }
}

/// Where the start, goal, route and walkers lie, against the built world.
fn check_placement(s: &Scenario, k: &mut Checker) {
    let describe = |p: P2| -> String {
        match s.region_at(p.0, p.1) {
            None => "outside every region".into(),
            Some(r) if !r.acceptable() => {
                format!(
                    "on {} in {}, which is unacceptable there",
                    r.terrain.name(),
                    r.name
                )
            }
            Some(_) => {
                let c = s.clearance(p.0, p.1);
                if c < MIN_ROUTE_CLEARANCE {
                    format!(
                        "{c:.2} m from a wall, obstacle or person: at least {MIN_ROUTE_CLEARANCE} m is needed"
                    )
                } else {
                    String::new()
                }
            }
        }
    };
    let start = (s.start.x, s.start.y);
    for (key, p) in [("start", start), ("goal", s.goal)] {
        let why = describe(p);
        if !why.is_empty() {
            k.problem(key, format!("({:.2}, {:.2}) is {why}", p.0, p.1));
        }
    }
    let d = (s.goal.0 - start.0).hypot(s.goal.1 - start.1);
    if d < 1.0 {
        k.problem(
            "goal",
            format!("is {d:.2} m from the start: at least 1 m is needed"),
        );
    }
    let route = &s.route;
    if let (Some(first), Some(last)) = (route.first(), route.last()) {
        let d0 = (first.0 - start.0).hypot(first.1 - start.1);
        if d0 > ROUTE_END_TOLERANCE {
            k.problem(
                "reference_route[0]",
                format!("is {d0:.2} m from the start: the route must begin within {ROUTE_END_TOLERANCE} m of it"),
            );
        }
        let d1 = (last.0 - s.goal.0).hypot(last.1 - s.goal.1);
        if d1 > ROUTE_END_TOLERANCE {
            k.problem(
                format!("reference_route[{}]", route.len() - 1),
                format!("is {d1:.2} m from the goal: the route must end within {ROUTE_END_TOLERANCE} m of it"),
            );
        }
    }
    for (i, p) in route.iter().enumerate() {
        let why = describe(*p);
        if !why.is_empty() {
            k.problem(
                format!("reference_route[{i}]"),
                format!("({:.2}, {:.2}) is {why}", p.0, p.1),
            );
        }
    }
    for (i, w) in route.windows(2).enumerate() {
        let key = format!("reference_route[{}]", i + 1);
        if s.segment_blocked(w[0], w[1]) {
            k.problem(
                &key,
                "the segment from the previous point crosses a wall or an obstacle",
            );
        } else if s.passes_between_group(w[0], w[1]) {
            k.problem(
                &key,
                "the segment from the previous point passes between the members of a group",
            );
        } else {
            let bad = s.unacceptable_length(w[0], w[1]);
            if bad > ROUTE_UNACCEPTABLE_SLACK {
                k.problem(
                    &key,
                    format!("the segment from the previous point crosses {bad:.2} m of unacceptable ground"),
                );
            }
        }
    }
    for (i, w) in s.walkers.iter().enumerate() {
        for (j, p) in w.path.iter().enumerate() {
            if s.region_at(p.0, p.1).is_none() {
                k.problem(
                    format!("walker[{i}].path[{j}]"),
                    format!("({:.2}, {:.2}) is outside every region", p.0, p.1),
                );
            }
        }
    }
    for (i, g) in s.groups.iter().enumerate() {
        for (j, p) in g.members.iter().enumerate() {
            if s.region_at(p.0, p.1).is_none() {
                k.problem(
                    format!("group[{i}].members[{j}]"),
                    format!("({:.2}, {:.2}) is outside every region", p.0, p.1),
                );
            }
        }
    }
}
