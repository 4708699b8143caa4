//! THE GROUND-TRUTH ANNOTATOR: a stand-in for a large VLM in the simulator.
//!
//! It does not look at the image. Given the marker table of a marked image
//! and the world it was taken in, it answers the numbers a careful human would
//! pick: markers on acceptable ground, with room around them, reachable in a
//! straight line that crosses no wall, no obstacle, no unacceptable ground and
//! does not pass between the members of a group, and in each row the one
//! closest to the scenario's reference route (which encodes the behaviour of
//! the region: keep right, go round the group, use the crosswalk, follow the
//! arrow). Its answers arrive after a simulated latency (sim time) so that
//! the pipeline's query scheduling is exercised.
//!
//! It also stands in for CLIP: the ground-truth context of the robot's region,
//! and whether a pixel shows paved ground.

use crate::geometry::{P2, polyline_length, polyline_project};
use crate::world::World;
use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use nalgebra::Point2;

/// Why the annotator would not pick a marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Its ground is unacceptable here (or inside an obstacle or a person).
    UnacceptableGround,
    /// Closer to a wall, obstacle or person than the annotator's clearance.
    TooClose,
}

/// The annotator's view of one marker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerVerdict {
    /// The marker's number.
    pub number: u32,
    /// Its candidate row (1 = nearest).
    pub row: usize,
    /// Where it lies, world frame.
    pub world: P2,
    /// Distance to the reference route, metres.
    pub route_distance: f64,
    /// Arc length along the reference route of its closest route point, metres.
    pub route_progress: f64,
    /// `None` when the marker is a possible pick.
    pub rejection: Option<Rejection>,
}

/// The ground-truth annotator (a stand-in for a VLM, not a VLM).
#[derive(Clone, PartialEq)]
pub struct Annotator {
    latency: f64,
    max_route_distance: f64,
    min_clearance: f64,
    max_unacceptable: f64,
}

impl std::fmt::Debug for Annotator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Annotator")
            .field("kind", &"ground-truth annotator (a stand-in for a VLM)")
            .field("latency_s", &self.latency)
            .field("max_route_distance", &self.max_route_distance)
            .field("min_clearance", &self.min_clearance)
            .finish()
    }
}

impl Default for Annotator {
    /// The paper's t_query: 5 s.
    fn default() -> Self {
        Annotator::new(Annotator::DEFAULT_LATENCY_S)
    }
}

/// Markers going back along the route by more than this are not picked, metres.
const BACKWARD_SLACK: f64 = 0.25;

impl Annotator {
    /// Default simulated answer time, seconds (the paper's t_query).
    pub const DEFAULT_LATENCY_S: f64 = 5.0;

    /// An annotator whose answers take `latency_s` seconds of sim time
    /// (negative or non-finite: 0).
    pub fn new(latency_s: f64) -> Annotator {
        Annotator {
            latency: if latency_s.is_finite() {
                latency_s.max(0.0)
            } else {
                0.0
            },
            max_route_distance: 1.5,
            min_clearance: 0.3,
            max_unacceptable: 0.75,
        }
    }

    /// A short name for logs and results: says plainly this is not a VLM.
    pub fn label(&self) -> &'static str {
        "ground-truth annotator (simulator stand-in for a VLM)"
    }

    /// Simulated answer time, seconds of sim time.
    pub fn latency(&self) -> f64 {
        self.latency
    }

    /// Picks in a row farther than this from the reference route are left
    /// out (default 1.5 m).
    pub fn with_max_route_distance(mut self, metres: f64) -> Annotator {
        self.max_route_distance = metres.max(0.0);
        self
    }

    /// Markers closer than this to a wall, obstacle or person are not picked (default 0.3 m).
    pub fn with_min_clearance(mut self, metres: f64) -> Annotator {
        self.min_clearance = metres.max(0.0);
        self
    }

    /// How the annotator sees each marker of `table`, taken at `robot_pose_at_capture`.
    pub fn verdicts(
        &self,
        world: &World,
        table: &MarkerTable,
        robot_pose_at_capture: Pose2,
    ) -> Vec<MarkerVerdict> {
        let s = world.scenario();
        let route = s.reference_route();
        table
            .markers
            .iter()
            .map(|m| {
                let p = robot_pose_at_capture.transform_point(Point2::new(m.point.0, m.point.1));
                let w = (p.x, p.y);
                let (route_distance, route_progress) = polyline_project(route, w);
                let rejection = if !world.is_acceptable_now(w.0, w.1) {
                    Some(Rejection::UnacceptableGround)
                } else if s.clearance(w.0, w.1) < self.min_clearance
                    || world.people().iter().any(|q| {
                        (q.position.0 - w.0).hypot(q.position.1 - w.1) - q.radius
                            < self.min_clearance
                    })
                {
                    Some(Rejection::TooClose)
                } else {
                    None
                };
                MarkerVerdict {
                    number: m.number,
                    row: m.row,
                    world: w,
                    route_distance,
                    route_progress,
                    rejection,
                }
            })
            .collect()
    }

    /// Whether a careful person would drive straight from `a` to `b`.
    fn segment_ok(&self, world: &World, a: P2, b: P2) -> bool {
        let s = world.scenario();
        !s.segment_blocked(a, b)
            && !s.passes_between_group(a, b)
            && s.unacceptable_length(a, b) <= self.max_unacceptable
    }

    /// The numbers a careful human would pick on this marked image: acceptable
    /// terrain, the region's behaviour, closest to the reference route; ordered
    /// near to far. Empty when no marker is acceptable.
    pub fn answer(
        &self,
        world: &World,
        table: &MarkerTable,
        robot_pose_at_capture: Pose2,
    ) -> Vec<u32> {
        let s = world.scenario();
        let route = s.reference_route();
        let route_len = polyline_length(route);
        let origin = (robot_pose_at_capture.x, robot_pose_at_capture.y);
        let (_, robot_progress) = polyline_project(route, origin);
        let verdicts: Vec<MarkerVerdict> = self
            .verdicts(world, table, robot_pose_at_capture)
            .into_iter()
            .filter(|v| v.rejection.is_none())
            .collect();
        let mut rows: Vec<usize> = verdicts.iter().map(|v| v.row).collect();
        rows.sort_unstable();
        rows.dedup();

        let mut picks = Vec::new();
        let (mut prev, mut prev_progress) = (origin, robot_progress);
        for row in rows {
            if prev_progress >= route_len - BACKWARD_SLACK && !picks.is_empty() {
                break; // At the goal: nothing beyond it.
            }
            let best = verdicts
                .iter()
                .filter(|v| v.row == row)
                .filter(|v| v.route_progress >= prev_progress - BACKWARD_SLACK)
                .filter(|v| self.segment_ok(world, prev, v.world))
                .min_by(|a, b| {
                    a.route_distance
                        .total_cmp(&b.route_distance)
                        .then(a.number.cmp(&b.number))
                });
            if let Some(b) = best
                && b.route_distance <= self.max_route_distance
            {
                picks.push(b.number);
                prev = b.world;
                prev_progress = b.route_progress;
            }
        }
        if picks.is_empty() {
            // Far from the route: the one marker that leads back to it best.
            if let Some(b) = verdicts
                .iter()
                .filter(|v| v.route_progress >= robot_progress - BACKWARD_SLACK)
                .filter(|v| self.segment_ok(world, origin, v.world))
                .min_by(|a, b| {
                    a.route_distance
                        .total_cmp(&b.route_distance)
                        .then(a.number.cmp(&b.number))
                })
            {
                picks.push(b.number);
            }
        }
        picks
    }

    /// Ground-truth stand-in for CLIP: the context label of the robot's region.
    pub fn context(&self, world: &World) -> Option<String> {
        world.context().map(str::to_string)
    }

    /// Ground-truth stand-in for CLIP's paved-patch check at pixel (u, v).
    pub fn is_paved(&self, world: &World, u: f64, v: f64) -> Option<bool> {
        world.is_paved_pixel(u, v)
    }
}
