//! Scenarios: the TOML files under `config/scenarios/`, parsed and validated
//! into a [`Scenario`] (every key is documented in `docs/scenarios.md`).

mod builtin;
mod file;
mod ground;
mod validate;

pub use builtin::{BUILTIN, builtin, builtin_scenarios, resolve, try_builtin_scenarios};
pub use ground::GroundIndex;

use crate::error::ScenarioError;
use crate::geometry::{
    Aabb, P2, Polygon, point_segment_distance, polyline_length, segments_intersect,
};
use convoi_core::frames::Pose2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The five scenario families of the paper (section V) and the behaviour each tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Indoor corridor: keep to the right.
    Corridor,
    /// Indoors with people: do not pass between the members of a group.
    People,
    /// Outdoor mixed terrain: stay on the pavement.
    Terrain,
    /// Crosswalk: cross the road on it.
    Crosswalk,
    /// Detour sign: go the way the arrow says.
    Detour,
}

impl Family {
    /// Every family, in the paper's order.
    pub const ALL: [Family; 5] = [
        Family::Corridor,
        Family::People,
        Family::Terrain,
        Family::Crosswalk,
        Family::Detour,
    ];

    /// The snake_case name used in scenario files (and as the context label).
    pub fn name(self) -> &'static str {
        match self {
            Family::Corridor => "corridor",
            Family::People => "people",
            Family::Terrain => "terrain",
            Family::Crosswalk => "crosswalk",
            Family::Detour => "detour",
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Ground classes, each with its look in the camera and on the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Terrain {
    /// Indoor floor tiles.
    IndoorFloor,
    /// Paved sidewalk slabs.
    Sidewalk,
    /// Grass.
    Grass,
    /// Gravel.
    Gravel,
    /// Asphalt road.
    Road,
    /// Zebra crosswalk on the road.
    Crosswalk,
}

impl Terrain {
    /// Every class.
    pub const ALL: [Terrain; 6] = [
        Terrain::IndoorFloor,
        Terrain::Sidewalk,
        Terrain::Grass,
        Terrain::Gravel,
        Terrain::Road,
        Terrain::Crosswalk,
    ];

    /// The snake_case name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Terrain::IndoorFloor => "indoor_floor",
            Terrain::Sidewalk => "sidewalk",
            Terrain::Grass => "grass",
            Terrain::Gravel => "gravel",
            Terrain::Road => "road",
            Terrain::Crosswalk => "crosswalk",
        }
    }

    /// Whether CLIP's paved-patch check should say "paved" (section IV-E):
    /// indoor floors, sidewalks and crosswalks (a walkway across the road);
    /// grass, gravel and plain asphalt are unpaved.
    pub fn is_paved(self) -> bool {
        matches!(
            self,
            Terrain::IndoorFloor | Terrain::Sidewalk | Terrain::Crosswalk
        )
    }
}

/// A terrain region: a polygon of one ground class with its context label.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// A name for messages (default `region[i]`).
    pub name: String,
    /// The ground class.
    pub terrain: Terrain,
    /// The ground-truth context label (a context of the catalogue, e.g. `corridor`).
    pub context: String,
    /// The outline, world frame.
    pub polygon: Polygon,
    /// Ground classes a careful person does not drive on here.
    pub unacceptable: Vec<Terrain>,
    /// Crosswalks: the direction people cross in, radians (the stripes lie across it).
    pub crossing: f64,
}

impl Region {
    /// Whether this region's own ground is acceptable here.
    pub fn acceptable(&self) -> bool {
        !self.unacceptable.contains(&self.terrain)
    }
}

/// What a behaviour region says about the ground inside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BehaviourKind {
    /// Where a careful person walks here (the right half of a corridor, the
    /// pavement, the crosswalk, the side a detour sign points to).
    Preferred,
    /// Where a careful person does not go (between the members of a group,
    /// the road outside the crosswalk, the barricaded side).
    Forbidden,
}

impl BehaviourKind {
    /// The word in scenario files and results.
    pub fn name(self) -> &'static str {
        match self {
            BehaviourKind::Preferred => "preferred",
            BehaviourKind::Forbidden => "forbidden",
        }
    }
}

/// A behaviour region (`[[behaviour]]`): ground the scenario's behaviour
/// prefers or forbids. The stand-in VLM picks by these, and the behaviour
/// metrics score the robot's trajectory against them; neither reads the
/// reference route.
#[derive(Debug, Clone, PartialEq)]
pub struct BehaviourRegion {
    /// A name for messages and results (default `behaviour[i]`).
    pub name: String,
    /// Preferred or forbidden.
    pub kind: BehaviourKind,
    /// The outline, world frame.
    pub polygon: Polygon,
}

/// A wall: a vertical polyline of zero thickness.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// Vertices, world frame.
    pub points: Vec<P2>,
    /// Height, metres.
    pub height: f64,
    /// Colour.
    pub color: [u8; 3],
}

/// An obstacle: a vertical extrusion of a polygon (a box, a barricade, a bench).
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// A name for messages.
    pub name: String,
    /// Footprint, world frame.
    pub polygon: Polygon,
    /// Height, metres.
    pub height: f64,
    /// Colour.
    pub color: [u8; 3],
    /// Red-and-white barricade stripes on its sides.
    pub stripes: bool,
}

/// What a walker does at the end of its path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WalkMode {
    /// Turn around and walk back, forever.
    #[default]
    BackAndForth,
    /// Walk back to the first point and start again.
    Loop,
    /// Stop at the last point.
    Once,
}

/// A pedestrian walking along waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
    /// Waypoints, world frame (at least two).
    pub path: Vec<P2>,
    /// Walking speed, m/s.
    pub speed: f64,
    /// End-of-path behaviour.
    pub mode: WalkMode,
    /// Seconds of sim time before the walker sets off.
    pub start_delay: f64,
    /// Body radius, metres.
    pub radius: f64,
    /// Height, metres.
    pub height: f64,
    /// Shirt colour.
    pub color: [u8; 3],
    /// Wait instead of walking into the robot.
    pub stop_for_robot: bool,
}

/// A group of people standing together and talking (they do not move).
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Where each member stands, world frame.
    pub members: Vec<P2>,
    /// Body radius, metres.
    pub radius: f64,
    /// Height, metres.
    pub height: f64,
}

/// Which way a detour sign's arrow points, as seen by someone facing the sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arrow {
    /// To the viewer's left.
    Left,
    /// To the viewer's right.
    Right,
}

/// A detour sign: an orange panel with an arrow (visual only: stand it on an obstacle).
#[derive(Debug, Clone, PartialEq)]
pub struct Sign {
    /// Centre of the panel's bottom edge, world frame.
    pub position: P2,
    /// Direction the front of the panel faces (towards whoever reads it), radians.
    pub facing: f64,
    /// Arrow direction as seen from the front.
    pub arrow: Arrow,
    /// Panel width, metres.
    pub width: f64,
    /// Panel height, metres.
    pub height: f64,
    /// Height of the panel's bottom edge above the ground, metres.
    pub bottom: f64,
}

/// A line painted on the ground (lane lines, stop lines, or a test patch).
#[derive(Debug, Clone, PartialEq)]
pub struct PaintedLine {
    /// Vertices, world frame.
    pub points: Vec<P2>,
    /// Width, metres.
    pub width: f64,
    /// Colour.
    pub color: [u8; 3],
    /// Dash length, metres (0: solid).
    pub dash: f64,
    /// Gap between dashes, metres.
    pub gap: f64,
}

/// A parsed and validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub(crate) name: String,
    pub(crate) family: Family,
    pub(crate) description: String,
    pub(crate) start: Pose2,
    pub(crate) goal: P2,
    pub(crate) route: Vec<P2>,
    pub(crate) regions: Vec<Region>,
    pub(crate) behaviour: Vec<BehaviourRegion>,
    pub(crate) walls: Vec<Wall>,
    pub(crate) obstacles: Vec<Obstacle>,
    pub(crate) walkers: Vec<Walker>,
    pub(crate) groups: Vec<Group>,
    pub(crate) signs: Vec<Sign>,
    pub(crate) lines: Vec<PaintedLine>,
    pub(crate) ceiling: Option<f64>,
    pub(crate) ground: GroundIndex,
    pub(crate) faults: Vec<crate::faults::Fault>,
}

/// Points closer than this to a wall are not acceptable ground, metres.
pub const WALL_MARGIN: f64 = 0.05;

/// Largest scenario file read, bytes.
pub const MAX_SCENARIO_BYTES: u64 = 4 << 20;

impl Scenario {
    /// Parses and validates a scenario file's text; every problem names its key.
    pub fn from_toml(text: &str) -> Result<Scenario, ScenarioError> {
        let raw = file::parse(text)?;
        validate::validate(raw)
    }

    /// Reads and validates a scenario file (at most [`MAX_SCENARIO_BYTES`]);
    /// errors name the file and the key.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        use std::io::Read;
        let read = |source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .map_err(read)?
            .take(MAX_SCENARIO_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(read)?;
        if text.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(read(std::io::Error::other(format!(
                "larger than {MAX_SCENARIO_BYTES} bytes, the limit for a scenario file"
            ))));
        }
        Scenario::from_toml(&text).map_err(|e| e.in_file(path))
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its family.
    pub fn family(&self) -> Family {
        self.family
    }

    /// A one-line description for people.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The robot's start pose, world frame.
    pub fn start(&self) -> Pose2 {
        self.start
    }

    /// The goal, world frame.
    pub fn goal(&self) -> (f64, f64) {
        self.goal
    }

    /// The careful human teleoperator's path from start to goal, world frame.
    pub fn reference_route(&self) -> &[(f64, f64)] {
        &self.route
    }

    /// Length of the reference route, metres.
    pub fn reference_length(&self) -> f64 {
        polyline_length(&self.route)
    }

    /// The terrain regions, bottom first (later regions lie on top).
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// The behaviour regions, in file order.
    pub fn behaviour_regions(&self) -> &[BehaviourRegion] {
        &self.behaviour
    }

    /// Whether `(x, y)` lies in a behaviour region of `kind`.
    pub fn behaviour_at(&self, x: f64, y: f64, kind: BehaviourKind) -> bool {
        self.behaviour
            .iter()
            .any(|b| b.kind == kind && b.polygon.contains((x, y)))
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The walking pedestrians.
    pub fn walkers(&self) -> &[Walker] {
        &self.walkers
    }

    /// The standing groups.
    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// The detour signs.
    pub fn signs(&self) -> &[Sign] {
        &self.signs
    }

    /// The painted lines.
    pub fn lines(&self) -> &[PaintedLine] {
        &self.lines
    }

    /// The faults the scenario injects (`faults = ["lidar_nan@10-15", ...]`).
    pub fn faults(&self) -> &[crate::faults::Fault] {
        &self.faults
    }

    /// Height of the ceiling over the whole scene (indoor scenarios), metres.
    pub fn ceiling(&self) -> Option<f64> {
        self.ceiling
    }

    /// The raster that finds the region under a point quickly.
    pub fn ground(&self) -> &GroundIndex {
        &self.ground
    }

    /// The box around every region, wall and obstacle.
    pub fn bounds(&self) -> Aabb {
        self.ground.bounds()
    }

    /// The region under (x, y) (the topmost one), if any.
    pub fn region_at(&self, x: f64, y: f64) -> Option<&Region> {
        self.ground
            .region_at(&self.regions, (x, y))
            .map(|i| &self.regions[i])
    }

    /// The ground class under (x, y), if any region covers it.
    pub fn terrain_at(&self, x: f64, y: f64) -> Option<Terrain> {
        self.region_at(x, y).map(|r| r.terrain)
    }

    /// The ground-truth context label of the region under (x, y).
    pub fn context_at(&self, x: f64, y: f64) -> Option<&str> {
        self.region_at(x, y).map(|r| r.context.as_str())
    }

    /// Whether a careful person would drive over (x, y): its region's terrain
    /// is acceptable there, and the point is inside no obstacle, no standing
    /// person and not on a wall. (Walkers move; [`crate::World::is_acceptable_now`]
    /// adds them.)
    pub fn is_acceptable(&self, x: f64, y: f64) -> bool {
        match self.region_at(x, y) {
            Some(r) if r.acceptable() => {}
            _ => return false,
        }
        let p = (x, y);
        if self.obstacles.iter().any(|o| o.polygon.contains(p)) {
            return false;
        }
        if self.groups.iter().any(|g| {
            g.members
                .iter()
                .any(|m| (m.0 - x).hypot(m.1 - y) < g.radius)
        }) {
            return false;
        }
        !self.walls.iter().any(|w| {
            w.points
                .windows(2)
                .any(|s| point_segment_distance(p, s[0], s[1]) < WALL_MARGIN)
        })
    }

    /// Distance from (x, y) to the nearest wall, obstacle or standing person
    /// (0 inside an obstacle or a person), metres.
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        let p = (x, y);
        let mut c = f64::INFINITY;
        for w in &self.walls {
            for s in w.points.windows(2) {
                c = c.min(point_segment_distance(p, s[0], s[1]));
            }
        }
        for o in &self.obstacles {
            if o.polygon.contains(p) {
                return 0.0;
            }
            c = c.min(o.polygon.boundary_distance(p));
        }
        for g in &self.groups {
            for m in &g.members {
                c = c.min(((m.0 - x).hypot(m.1 - y) - g.radius).max(0.0));
            }
        }
        c
    }

    /// Whether the segment a–b passes between two members of a standing group
    /// (crosses the line joining them).
    pub fn passes_between_group(&self, a: P2, b: P2) -> bool {
        self.groups.iter().any(|g| {
            let m = &g.members;
            (0..m.len()).any(|i| (i + 1..m.len()).any(|j| segments_intersect(a, b, m[i], m[j])))
        })
    }

    /// Whether the segment a–b crosses a wall or an obstacle's outline.
    pub fn segment_blocked(&self, a: P2, b: P2) -> bool {
        self.walls.iter().any(|w| {
            w.points
                .windows(2)
                .any(|s| segments_intersect(a, b, s[0], s[1]))
        }) || self.obstacles.iter().any(|o| {
            o.polygon.contains(a)
                || o.polygon.contains(b)
                || o.polygon
                    .edges()
                    .any(|(c, d)| segments_intersect(a, b, c, d))
        })
    }

    /// Metres of the segment a–b that lie on unacceptable ground (sampled every 5 cm).
    pub fn unacceptable_length(&self, a: P2, b: P2) -> f64 {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / 0.05).ceil().max(1.0) as usize;
        let bad = (0..n)
            .filter(|&i| {
                let t = (i as f64 + 0.5) / n as f64;
                let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                match self.region_at(p.0, p.1) {
                    Some(r) => !r.acceptable(),
                    None => true,
                }
            })
            .count();
        len * bad as f64 / n as f64
    }
}
