//! THE GROUND-TRUTH ANNOTATOR: a stand-in for a large VLM in the simulator.
//!
//! It does not look at the image. Given the marker table of a marked image
//! and the rules of the world it was taken in ([`RulesView`]), it answers the
//! numbers a careful human would pick by those rules: markers on acceptable
//! ground, with room around them, outside the scenario's forbidden regions,
//! reachable in a straight line that crosses no wall, no obstacle, no
//! unacceptable ground, no forbidden region and does not pass between the
//! members of a group; in each row, a marker in a preferred region when the
//! row has one, and of those the one nearest the goal. It never reads the
//! scenario's reference route (the view has no way to it), so the distance
//! from the robot's path to that route measures how far rule-following picks
//! and a human route agree. Its answers arrive after a simulated latency
//! (sim time) so that the pipeline's query scheduling is exercised.
//!
//! It also stands in for CLIP: the ground-truth context of the robot's region,
//! and whether a pixel shows paved ground.

use crate::geometry::P2;
use crate::rules::RulesView;
use crate::scenario::BehaviourKind;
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
    /// Inside one of the scenario's forbidden behaviour regions.
    Forbidden,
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
    /// Distance to the goal, metres.
    pub goal_distance: f64,
    /// Whether it lies in a preferred behaviour region.
    pub preferred: bool,
    /// `None` when the marker is a possible pick.
    pub rejection: Option<Rejection>,
}

/// The ground-truth annotator (a stand-in for a VLM, not a VLM).
#[derive(Clone, PartialEq)]
pub struct Annotator {
    latency: f64,
    min_clearance: f64,
    max_unacceptable: f64,
}

impl std::fmt::Debug for Annotator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Annotator")
            .field("kind", &"ground-truth annotator (a stand-in for a VLM)")
            .field("latency_s", &self.latency)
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

/// A pick may lie farther from the goal than the one before it by this much, metres.
const BACKWARD_SLACK: f64 = 0.5;
/// Closer than this to the goal, nothing more is picked, metres.
const AT_GOAL: f64 = 0.75;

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

    /// Markers closer than this to a wall, obstacle or person are not picked (default 0.3 m).
    pub fn with_min_clearance(mut self, metres: f64) -> Annotator {
        self.min_clearance = metres.max(0.0);
        self
    }

    /// How the annotator sees each marker of `table`, taken at `robot_pose_at_capture`.
    pub fn verdicts(
        &self,
        rules: RulesView<'_>,
        table: &MarkerTable,
        robot_pose_at_capture: Pose2,
    ) -> Vec<MarkerVerdict> {
        let goal = rules.goal();
        table
            .markers
            .iter()
            .map(|m| {
                let p = robot_pose_at_capture.transform_point(Point2::new(m.point.0, m.point.1));
                let w = (p.x, p.y);
                let rejection = if !rules.is_acceptable_now(w.0, w.1) {
                    Some(Rejection::UnacceptableGround)
                } else if rules.clearance(w.0, w.1) < self.min_clearance
                    || rules.people().iter().any(|q| {
                        (q.position.0 - w.0).hypot(q.position.1 - w.1) - q.radius
                            < self.min_clearance
                    })
                {
                    Some(Rejection::TooClose)
                } else if rules.is_in(w, BehaviourKind::Forbidden) {
                    Some(Rejection::Forbidden)
                } else {
                    None
                };
                MarkerVerdict {
                    number: m.number,
                    row: m.row,
                    world: w,
                    goal_distance: (goal.0 - w.0).hypot(goal.1 - w.1),
                    preferred: rules.is_in(w, BehaviourKind::Preferred),
                    rejection,
                }
            })
            .collect()
    }

    /// Whether a careful person would drive straight from `a` to `b`.
    fn segment_ok(&self, rules: RulesView<'_>, a: P2, b: P2) -> bool {
        !rules.segment_blocked(a, b)
            && !rules.passes_between_group(a, b)
            && rules.unacceptable_length(a, b) <= self.max_unacceptable
            && !rules.crosses_forbidden(a, b)
    }

    /// The numbers a careful human would pick on this marked image by the
    /// scenario's rules, ordered near to far: in each row a reachable
    /// acceptable marker, a preferred one when the row has one, nearest the
    /// goal — or, in the rows before the preferred marker nearest the goal
    /// (the waypoint the rules point to), nearest that marker. Empty when no
    /// marker is acceptable.
    pub fn answer(
        &self,
        rules: RulesView<'_>,
        table: &MarkerTable,
        robot_pose_at_capture: Pose2,
    ) -> Vec<u32> {
        let goal = rules.goal();
        let origin = (robot_pose_at_capture.x, robot_pose_at_capture.y);
        let dist = |p: P2| (goal.0 - p.0).hypot(goal.1 - p.1);
        let verdicts: Vec<MarkerVerdict> = self
            .verdicts(rules, table, robot_pose_at_capture)
            .into_iter()
            .filter(|v| v.rejection.is_none())
            .collect();
        let mut rows: Vec<usize> = verdicts.iter().map(|v| v.row).collect();
        rows.sort_unstable();
        rows.dedup();

        // Nearest `target` (ties: the lower number).
        let nearest = |cands: &mut dyn Iterator<Item = &MarkerVerdict>,
                       target: P2|
         -> Option<MarkerVerdict> {
            let d = |v: &MarkerVerdict| (target.0 - v.world.0).hypot(target.1 - v.world.1);
            cands
                .copied()
                .min_by(|a, b| d(a).total_cmp(&d(b)).then(a.number.cmp(&b.number)))
        };
        // Where the rules say to go first: the preferred marker nearest the
        // goal (the side the sign points to, the crosswalk, the right half),
        // if one is on the image; the rows before it head for it.
        let waypoint = nearest(
            &mut verdicts
                .iter()
                .filter(|v| v.preferred && v.goal_distance <= dist(origin) + BACKWARD_SLACK),
            goal,
        );
        let mut picks = Vec::new();
        let mut prev = origin;
        for row in rows {
            if dist(prev) < AT_GOAL {
                break; // At the goal: nothing beyond it.
            }
            let target = match waypoint {
                Some(w) if row < w.row => w.world,
                _ => goal,
            };
            let to_target = |p: P2| (target.0 - p.0).hypot(target.1 - p.1);
            let reachable: Vec<&MarkerVerdict> = verdicts
                .iter()
                .filter(|v| v.row == row)
                .filter(|v| to_target(v.world) <= to_target(prev) + BACKWARD_SLACK)
                .filter(|v| self.segment_ok(rules, prev, v.world))
                .collect();
            let best = nearest(
                &mut reachable.iter().copied().filter(|v| v.preferred),
                target,
            )
            .or_else(|| nearest(&mut reachable.iter().copied(), target));
            if let Some(b) = best {
                picks.push(b.number);
                prev = b.world;
            }
        }
        if picks.is_empty() && dist(origin) >= AT_GOAL {
            // No row toward the goal from the last pick: the one marker
            // reachable from the robot that is no farther from the goal than
            // the robot (nothing behind it: facing away, the answer is empty).
            if let Some(b) = nearest(
                &mut verdicts
                    .iter()
                    .filter(|v| v.goal_distance <= dist(origin) + BACKWARD_SLACK)
                    .filter(|v| self.segment_ok(rules, origin, v.world)),
                goal,
            ) {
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
