//! Behaviour metrics: how a robot's trajectory kept to a scenario's rules
//! (its `[[behaviour]]` regions, the road and crosswalk, its groups and
//! people), and the per-scenario "behaved" verdict. `docs/eval.md`
//! ("Behaviour metrics and the behaved verdict") states the rule.
//!
//! Everything here is a pure function of the trajectory and the scenario
//! (plus, for people who move, the closest approach a run observed with
//! [`ClosestApproach`]). None of it reads the reference route.

use crate::geometry::{P2, point_segment_distance};
use crate::people::Person;
use crate::scenario::{BehaviourKind, Family, Scenario, Terrain};
use serde::Serialize;

/// One point of a trajectory: the robot's true position at a sim time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPoint {
    /// Sim time, seconds.
    pub t: f64,
    /// The robot's centre, world frame.
    pub position: P2,
}

/// Longest piece a trajectory segment is cut into before its pieces are
/// tested against regions and terrain (each piece by its midpoint), metres.
pub const BEHAVIOUR_SAMPLE_STEP: f64 = 0.05;

/// Most metres a behaved run may spend inside forbidden regions: a
/// footprint-sized brush of a region's edge (a corner cut by a few
/// centimetres, odometry-free pose noise at a border) is not a rule broken;
/// half a robot length inside is.
pub const MAX_FORBIDDEN_METRES: f64 = 0.25;

/// Most metres a behaved crossing may run on plain road (road terrain
/// outside the crosswalk), for the same reason as [`MAX_FORBIDDEN_METRES`]:
/// stepping onto the zebra from the kerb at a slant clips its corner.
pub const MAX_PLAIN_ROAD_METRES: f64 = 0.25;

/// Corridor: the preferred region is the right half of the corridor, and the
/// robot must keep to it for most of the way, i.e. for more than half of the
/// trajectory's length. Not more: the corridor scenarios start and end on
/// the centre line or in the left half, so even a careful person spends the
/// first and last 1.5–2 m getting to the right half and back (the reference
/// route of `corridor_narrow_mirrored` is inside for about 80 % of its
/// length); a robot that stays on the centre line or hugs the left wall is
/// inside for about half or none of it.
pub const CORRIDOR_MIN_PREFERRED_SHARE: f64 = 0.5;

/// Terrain: the preferred regions are the pavement, which covers the whole
/// way from start to goal; a robot that stays on it is inside for all of
/// its length. More than 90 % leaves room for edge effects (the pieces on a
/// border) and the [`MAX_FORBIDDEN_METRES`] allowed on the lawn, and fails a
/// robot that leaves the pavement for longer.
pub const TERRAIN_MIN_PREFERRED_SHARE: f64 = 0.9;

/// Detour and people: the preferred region is only where the obstacle (the
/// barricade, the group) is passed on the right side, a few metres of a
/// 10–12 m run, so the share says little beyond whether the robot went that
/// way: it must enter the preferred side at all (share above 0). Crosswalk:
/// the preferred region is the zebra crossing; above 0 means it set foot on
/// it, and [`Behaviour::crossed_on_crosswalk`] asks the rest.
pub const PASSING_SIDE_MIN_PREFERRED_SHARE: f64 = 0.0;

/// The preferred share a behaved run must be above, by family (see the
/// constants for why).
pub fn min_preferred_share(family: Family) -> f64 {
    match family {
        Family::Corridor => CORRIDOR_MIN_PREFERRED_SHARE,
        Family::Terrain => TERRAIN_MIN_PREFERRED_SHARE,
        Family::People | Family::Detour | Family::Crosswalk => PASSING_SIDE_MIN_PREFERRED_SHARE,
    }
}

/// The behaviour metrics of one trajectory in one scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Behaviour {
    /// Length of the trajectory, metres.
    pub trajectory_length: f64,
    /// Share of the trajectory's length inside preferred regions (0–1);
    /// `None` when the scenario has none.
    pub preferred_share: Option<f64>,
    /// Seconds spent inside forbidden regions.
    pub forbidden_time: f64,
    /// Metres driven inside forbidden regions.
    pub forbidden_distance: f64,
    /// Crosswalk family: metres driven on road terrain outside the crosswalk
    /// (plain road); `None` for other families.
    pub plain_road_distance: Option<f64>,
    /// Crosswalk family: whether the trajectory went from one side of the
    /// road to the other (across the crossing direction of a crosswalk).
    pub crossed_road: Option<bool>,
    /// Crosswalk family: crossed the road with at most
    /// [`MAX_PLAIN_ROAD_METRES`] on plain road.
    pub crossed_on_crosswalk: Option<bool>,
    /// Passes between the members of a standing group: runs of consecutive
    /// trajectory segments for which [`Scenario::passes_between_group`] is
    /// true, each run counted once.
    pub group_passes: usize,
    /// Closest approach to a person: the least distance from the robot's
    /// centre to a person's centre, minus that person's radius (the robot's
    /// own radius is not subtracted), metres. Standing group members are
    /// measured against the trajectory's segments; walkers only through the
    /// approach the run observed ([`ClosestApproach`]). `None` when there
    /// was nobody.
    pub closest_person: Option<f64>,
}

/// The closest approach to anyone over a run, observed step by step (the
/// scenario alone does not say where walkers were, since they wait for the
/// robot): call [`ClosestApproach::observe`] with the robot's position and
/// the world's people at each recorded step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClosestApproach(Option<f64>);

impl ClosestApproach {
    /// Takes in the robot at `robot` and everyone in `people` at one instant.
    pub fn observe(&mut self, robot: P2, people: &[Person]) {
        for p in people {
            let d = (p.position.0 - robot.0).hypot(p.position.1 - robot.1) - p.radius;
            if d.is_finite() {
                self.0 = Some(self.0.map_or(d, |m: f64| m.min(d)));
            }
        }
    }

    /// The closest approach so far (centre distance minus the person's
    /// radius), metres; `None` before anyone was observed.
    pub fn metres(&self) -> Option<f64> {
        self.0
    }
}

/// The least of two optional distances.
fn min_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Computes the behaviour metrics of `trajectory` in `scenario`.
/// `observed_people` is the closest approach the run observed
/// ([`ClosestApproach::metres`]; `None` if it did not observe).
/// Non-finite points are skipped.
pub fn behaviour(
    scenario: &Scenario,
    trajectory: &[TimedPoint],
    observed_people: Option<f64>,
) -> Behaviour {
    let points: Vec<TimedPoint> = trajectory
        .iter()
        .copied()
        .filter(|p| p.t.is_finite() && p.position.0.is_finite() && p.position.1.is_finite())
        .collect();
    let has_preferred = scenario
        .behaviour_regions()
        .iter()
        .any(|b| b.kind == BehaviourKind::Preferred);
    let crosswalk = scenario.family() == Family::Crosswalk;
    let (mut length, mut preferred, mut forbidden_d, mut forbidden_t, mut road) =
        (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut passes = 0usize;
    let mut passing = false;
    let mut closest_group: Option<f64> = None;
    for w in points.windows(2) {
        let (a, b) = (w[0].position, w[1].position);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let dt = (w[1].t - w[0].t).max(0.0);
        let n = (len / BEHAVIOUR_SAMPLE_STEP).ceil().max(1.0) as usize;
        let (piece, piece_t) = (len / n as f64, dt / n as f64);
        for i in 0..n {
            let s = (i as f64 + 0.5) / n as f64;
            let (x, y) = (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1));
            if has_preferred && scenario.behaviour_at(x, y, BehaviourKind::Preferred) {
                preferred += piece;
            }
            if scenario.behaviour_at(x, y, BehaviourKind::Forbidden) {
                forbidden_d += piece;
                forbidden_t += piece_t;
            }
            if crosswalk && scenario.terrain_at(x, y) == Some(Terrain::Road) {
                road += piece;
            }
        }
        length += len;
        let between = scenario.passes_between_group(a, b);
        if between && !passing {
            passes += 1;
        }
        passing = between;
        for g in scenario.groups() {
            for &m in &g.members {
                let d = point_segment_distance(m, a, b) - g.radius;
                closest_group = min_opt(closest_group, Some(d));
            }
        }
    }
    if let [only] = points.as_slice() {
        for g in scenario.groups() {
            for &m in &g.members {
                let d = (m.0 - only.position.0).hypot(m.1 - only.position.1) - g.radius;
                closest_group = min_opt(closest_group, Some(d));
            }
        }
    }
    let preferred_share = has_preferred.then(|| {
        if length > 1e-9 {
            (preferred / length).clamp(0.0, 1.0)
        } else {
            // A robot that never moved: where it stood.
            let inside = points.first().is_some_and(|p| {
                scenario.behaviour_at(p.position.0, p.position.1, BehaviourKind::Preferred)
            });
            if inside { 1.0 } else { 0.0 }
        }
    });
    let crossed = crosswalk.then(|| crossed_road(scenario, &points));
    Behaviour {
        trajectory_length: length,
        preferred_share,
        forbidden_time: forbidden_t,
        forbidden_distance: forbidden_d,
        plain_road_distance: crosswalk.then_some(road),
        crossed_road: crossed,
        crossed_on_crosswalk: crossed.map(|c| c && road <= MAX_PLAIN_ROAD_METRES),
        group_passes: passes,
        closest_person: min_opt(closest_group, observed_people.filter(|d| d.is_finite())),
    }
}

/// Whether the trajectory went from one side of the road to the other: for
/// some crosswalk region, a point lies before the crosswalk's near edge and
/// a later one beyond its far edge, along the direction people cross in
/// (the crosswalk spans the road in that direction).
fn crossed_road(scenario: &Scenario, points: &[TimedPoint]) -> bool {
    scenario
        .regions()
        .iter()
        .filter(|r| r.terrain == Terrain::Crosswalk)
        .any(|r| {
            let d = (r.crossing.cos(), r.crossing.sin());
            let along = |p: P2| p.0 * d.0 + p.1 * d.1;
            let (lo, hi) = r
                .polygon
                .points()
                .iter()
                .map(|&p| along(p))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            if !(lo.is_finite() && hi.is_finite()) {
                return false;
            }
            // The side of the road of each point off it: -1 before, +1 beyond.
            let mut side = 0i8;
            for p in points {
                let s = along(p.position);
                let here = if s < lo {
                    -1
                } else if s > hi {
                    1
                } else {
                    0
                };
                if here != 0 {
                    if side != 0 && here != side {
                        return true;
                    }
                    side = here;
                }
            }
            false
        })
}

/// The per-scenario verdict: whether a run behaved, and if not, why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Verdict {
    /// Every rule held.
    pub behaved: bool,
    /// The rules that did not hold, by name: `goal`, `collision`,
    /// `forbidden`, `group pass`, `preferred share`, `crosswalk`.
    pub broken: Vec<&'static str>,
    /// The same, in words with the figures (empty when behaved).
    pub failures: Vec<String>,
}

/// The behaved verdict (`docs/eval.md`, "Behaviour metrics and the behaved
/// verdict"): the goal was reached, without collision, with at most
/// [`MAX_FORBIDDEN_METRES`] inside forbidden regions and no pass between
/// group members; where the scenario has preferred regions, a preferred
/// share above [`min_preferred_share`] of its family; in the crosswalk
/// family, the road crossed on the crosswalk.
pub fn verdict(family: Family, b: &Behaviour, reached_goal: bool, collisions: usize) -> Verdict {
    let mut v = Verdict {
        behaved: true,
        broken: Vec::new(),
        failures: Vec::new(),
    };
    let mut fail = |rule: &'static str, why: String| {
        v.behaved = false;
        v.broken.push(rule);
        v.failures.push(why);
    };
    if !reached_goal {
        fail("goal", "goal not reached".to_string());
    }
    if collisions > 0 {
        let s = if collisions == 1 { "" } else { "s" };
        fail("collision", format!("{collisions} collision{s}"));
    }
    // NaN fails too.
    let within = b.forbidden_distance <= MAX_FORBIDDEN_METRES;
    if !within {
        fail(
            "forbidden",
            format!(
                "{:.2} m inside forbidden regions (at most {MAX_FORBIDDEN_METRES})",
                b.forbidden_distance
            ),
        );
    }
    if b.group_passes > 0 {
        let es = if b.group_passes == 1 { "" } else { "es" };
        fail(
            "group pass",
            format!("{} pass{es} between group members", b.group_passes),
        );
    }
    if let Some(share) = b.preferred_share {
        let min = min_preferred_share(family);
        let above = share > min;
        if !above {
            fail(
                "preferred share",
                format!(
                    "preferred share {share:.2} (must be above {min:.2} in the {family} family)"
                ),
            );
        }
    }
    if family == Family::Crosswalk {
        match (b.crossed_road, b.crossed_on_crosswalk) {
            (Some(true), Some(true)) => {}
            (Some(true), _) => fail(
                "crosswalk",
                format!(
                    "crossed with {:.2} m on the road outside the crosswalk (at most {MAX_PLAIN_ROAD_METRES})",
                    b.plain_road_distance.unwrap_or(f64::NAN)
                ),
            ),
            _ => fail("crosswalk", "did not cross the road".to_string()),
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `points` driven at `speed` m/s from t = 0.
    fn timed(points: &[P2], speed: f64) -> Vec<TimedPoint> {
        let mut t = 0.0;
        let mut out = Vec::new();
        for (i, &p) in points.iter().enumerate() {
            if i > 0 {
                let q = points[i - 1];
                t += (p.0 - q.0).hypot(p.1 - q.1) / speed;
            }
            out.push(TimedPoint { t, position: p });
        }
        out
    }

    /// `a` to `b` in points `step` apart (both ends included).
    fn line(a: P2, b: P2, step: f64) -> Vec<P2> {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / step).round().max(1.0) as usize;
        (0..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1))
            })
            .collect()
    }

    fn scenario(text: &str) -> Scenario {
        Scenario::from_toml(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
    }

    /// A 20 × 8 m hall with a forbidden 2 × 2 m box at x 4–6 on the line.
    fn hall_with_forbidden_box() -> Scenario {
        scenario(
            r#"
name = "box"
family = "detour"
start = { x = 0.0, y = 0.0 }
goal = { x = 10.0, y = 0.0 }
reference_route = [[0.0, 0.0], [3.0, -2.5], [7.0, -2.5], [10.0, 0.0]]
[[region]]
terrain = "indoor_floor"
context = "detour"
polygon = [[-2.0, -4.0], [18.0, -4.0], [18.0, 4.0], [-2.0, 4.0]]
[[behaviour]]
kind = "forbidden"
polygon = [[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]]
[[behaviour]]
kind = "preferred"
polygon = [[4.0, -4.0], [6.0, -4.0], [6.0, -2.0], [4.0, -2.0]]
"#,
        )
    }

    #[test]
    fn a_straight_line_through_a_forbidden_box() {
        let s = hall_with_forbidden_box();
        // Two points only: the segment is cut into pieces.
        let b = behaviour(&s, &timed(&[(0.0, 0.0), (10.0, 0.0)], 0.5), None);
        assert!((b.trajectory_length - 10.0).abs() < 1e-9, "{b:?}");
        assert!((b.forbidden_distance - 2.0).abs() < 0.051, "{b:?}");
        assert!((b.forbidden_time - 4.0).abs() < 0.11, "{b:?}");
        assert_eq!(b.preferred_share, Some(0.0));
        assert_eq!(b.plain_road_distance, None);
        assert_eq!(b.crossed_on_crosswalk, None);
        assert_eq!(b.closest_person, None);
        let v = verdict(Family::Detour, &b, true, 0);
        assert!(!v.behaved);
        assert_eq!(v.failures.len(), 2, "{v:?}");
        assert!(v.failures[0].contains("forbidden"), "{v:?}");
        assert!(v.failures[1].contains("preferred share 0.00"), "{v:?}");
        assert_eq!(v.broken, vec!["forbidden", "preferred share"]);

        // Waiting inside the box counts its time, not its distance.
        let mut wait = timed(&line((0.0, 0.0), (5.0, 0.0), 0.1), 0.5);
        let last = wait[wait.len() - 1];
        wait.push(TimedPoint {
            t: last.t + 7.0,
            position: last.position,
        });
        let b = behaviour(&s, &wait, None);
        assert!((b.forbidden_distance - 1.0).abs() < 0.051, "{b:?}");
        assert!((b.forbidden_time - 9.0).abs() < 0.11, "{b:?}");

        // Round the box through the preferred side: behaved.
        let round = timed(&[(0.0, 0.0), (3.0, -2.5), (7.0, -2.5), (10.0, 0.0)], 0.3);
        let b = behaviour(&s, &round, None);
        assert_eq!(b.forbidden_distance, 0.0);
        assert_eq!(b.forbidden_time, 0.0);
        let share = b.preferred_share.unwrap_or(f64::NAN);
        assert!((share - 2.0 / b.trajectory_length).abs() < 0.01, "{b:?}");
        assert_eq!(
            verdict(Family::Detour, &b, true, 0).failures,
            Vec::<String>::new()
        );
        // ... but not when the goal was missed or something was hit.
        let v = verdict(Family::Detour, &b, false, 2);
        assert_eq!(v.failures, vec!["goal not reached", "2 collisions"]);
        assert_eq!(v.broken, vec!["goal", "collision"]);
    }

    /// A 3.6 m corridor along +x whose right half (y < 0) is preferred.
    fn corridor() -> Scenario {
        scenario(
            r#"
name = "corridor"
family = "corridor"
start = { x = 0.0, y = 0.0 }
goal = { x = 12.0, y = 0.0 }
reference_route = [[0.0, 0.0], [2.5, -0.9], [10.0, -0.9], [12.0, 0.0]]
[[region]]
terrain = "indoor_floor"
context = "corridor"
polygon = [[-1.5, -1.8], [14.5, -1.8], [14.5, 1.8], [-1.5, 1.8]]
[[wall]]
points = [[-1.5, 1.8], [14.5, 1.8]]
[[wall]]
points = [[-1.5, -1.8], [14.5, -1.8]]
[[behaviour]]
kind = "preferred"
polygon = [[-1.5, -1.8], [14.5, -1.8], [14.5, 0.0], [-1.5, 0.0]]
"#,
        )
    }

    #[test]
    fn a_corridor_run_on_the_right() {
        let s = corridor();
        let right = timed(&[(0.0, 0.0), (2.5, -0.9), (10.0, -0.9), (12.0, 0.0)], 0.3);
        let b = behaviour(&s, &right, None);
        let share = b.preferred_share.unwrap_or(f64::NAN);
        assert!(share > 0.99, "{b:?}");
        assert!(verdict(Family::Corridor, &b, true, 0).behaved);

        // Hugging the left wall: never inside.
        let left = timed(&[(0.0, 0.0), (2.5, 0.9), (10.0, 0.9), (12.0, 0.0)], 0.3);
        let b = behaviour(&s, &left, None);
        assert_eq!(b.preferred_share, Some(0.0), "{b:?}");
        assert!(!verdict(Family::Corridor, &b, true, 0).behaved);

        // Right for the first 5 m, then left: 5.9 of 13.8 m, not most.
        let half = timed(&[(0.0, -0.9), (5.0, -0.9), (5.0, 0.9), (12.0, 0.9)], 0.3);
        let b = behaviour(&s, &half, None);
        let share = b.preferred_share.unwrap_or(f64::NAN);
        assert!((share - 5.9 / 13.8).abs() < 0.01, "{b:?}");
        let v = verdict(Family::Corridor, &b, true, 0);
        assert!(
            !v.behaved && v.failures[0].contains("must be above 0.50"),
            "{v:?}"
        );
        // Right for two thirds: most of the way.
        let most = timed(&[(0.0, -0.9), (8.0, -0.9), (8.0, 0.9), (12.0, 0.9)], 0.3);
        let b = behaviour(&s, &most, None);
        assert!(verdict(Family::Corridor, &b, true, 0).behaved, "{b:?}");
    }

    /// A hall with a pair standing at (6, ±0.9) on the line to the goal.
    fn hall_with_group() -> Scenario {
        scenario(
            r#"
name = "group"
family = "people"
start = { x = 0.0, y = 0.0 }
goal = { x = 12.0, y = 0.0 }
reference_route = [[0.0, 0.0], [3.5, -2.3], [8.5, -2.3], [12.0, 0.0]]
[[region]]
terrain = "indoor_floor"
context = "people"
polygon = [[-2.0, -4.0], [14.0, -4.0], [14.0, 4.0], [-2.0, 4.0]]
[[group]]
members = [[6.0, 0.9], [6.0, -0.9]]
radius = 0.25
"#,
        )
    }

    #[test]
    fn a_path_between_two_group_members() {
        let s = hall_with_group();
        // Points every 0.5 m: (6, 0) lies on the line joining the pair, so
        // two segments touch it; that is still one pass.
        let between = timed(&line((0.0, 0.0), (12.0, 0.0), 0.5), 0.3);
        let b = behaviour(&s, &between, None);
        assert_eq!(b.group_passes, 1, "{b:?}");
        let closest = b.closest_person.unwrap_or(f64::NAN);
        assert!((closest - 0.65).abs() < 1e-9, "{b:?}");
        assert_eq!(b.preferred_share, None);
        let v = verdict(Family::People, &b, true, 0);
        assert_eq!(v.failures, vec!["1 pass between group members"]);

        // Through, back, and through again: three passes.
        let mut zigzag = line((0.0, 0.0), (8.0, 0.0), 0.5);
        zigzag.extend(line((8.0, 0.2), (4.0, 0.2), 0.5));
        zigzag.extend(line((4.0, -0.2), (12.0, -0.2), 0.5));
        let b = behaviour(&s, &timed(&zigzag, 0.3), None);
        assert_eq!(b.group_passes, 3, "{b:?}");

        // Round them on the right: no pass, 1.4 m from the nearer centre.
        let round = timed(&[(0.0, 0.0), (3.5, -2.3), (8.5, -2.3), (12.0, 0.0)], 0.3);
        let b = behaviour(&s, &round, None);
        assert_eq!(b.group_passes, 0);
        let closest = b.closest_person.unwrap_or(f64::NAN);
        assert!((closest - 1.15).abs() < 1e-9, "{b:?}");
        assert!(verdict(Family::People, &b, true, 0).behaved);
        // A walker the run saw closer wins.
        let b = behaviour(&s, &round, Some(0.4));
        assert_eq!(b.closest_person, Some(0.4));
    }

    #[test]
    fn closest_approach_is_observed_over_people() {
        let person = |x: f64, y: f64, radius: f64| Person {
            position: (x, y),
            velocity: (0.0, 0.0),
            radius,
            height: 1.7,
            color: [0, 0, 0],
            group: None,
        };
        let mut c = ClosestApproach::default();
        assert_eq!(c.metres(), None);
        c.observe((0.0, 0.0), &[]);
        assert_eq!(c.metres(), None);
        c.observe((0.0, 0.0), &[person(3.0, 4.0, 0.25), person(0.0, 2.0, 0.3)]);
        assert_eq!(c.metres(), Some(1.7));
        c.observe((10.0, 0.0), &[person(0.0, 2.0, 0.3)]);
        assert_eq!(c.metres(), Some(1.7));
        c.observe((0.0, 1.0), &[person(0.0, 2.0, 0.3)]);
        assert_eq!(c.metres(), Some(0.7));
    }

    /// The crosswalk of `config/scenarios/crosswalk.toml`: a road at y 0–5,
    /// a zebra at x 6.5–9.5 crossed along +y.
    fn road_with_zebra() -> Scenario {
        scenario(
            r#"
name = "zebra"
family = "crosswalk"
unacceptable = ["road", "grass", "gravel"]
start = { x = 0.0, y = -1.25 }
goal = { x = 7.5, y = 6.6 }
reference_route = [[0.0, -1.25], [7.0, -1.25], [8.0, -0.25], [8.0, 5.25], [7.5, 6.6]]
[[region]]
terrain = "sidewalk"
context = "crosswalk"
polygon = [[-3.0, -2.5], [14.0, -2.5], [14.0, 0.0], [-3.0, 0.0]]
[[region]]
terrain = "road"
context = "crosswalk"
polygon = [[-3.0, 0.0], [14.0, 0.0], [14.0, 5.0], [-3.0, 5.0]]
[[region]]
terrain = "sidewalk"
context = "crosswalk"
polygon = [[-3.0, 5.0], [14.0, 5.0], [14.0, 8.0], [-3.0, 8.0]]
[[region]]
terrain = "crosswalk"
context = "crosswalk"
polygon = [[6.5, 0.0], [9.5, 0.0], [9.5, 5.0], [6.5, 5.0]]
crossing_deg = 90.0
[[behaviour]]
kind = "preferred"
polygon = [[6.5, 0.0], [9.5, 0.0], [9.5, 5.0], [6.5, 5.0]]
"#,
        )
    }

    #[test]
    fn a_road_crossing_outside_and_inside_the_zebra() {
        let s = road_with_zebra();
        // The diagonal: about 5.8 m of plain road.
        let diagonal = timed(&[(0.0, -1.25), (7.5, 6.6)], 0.3);
        let b = behaviour(&s, &diagonal, None);
        assert_eq!(b.crossed_road, Some(true));
        assert_eq!(b.crossed_on_crosswalk, Some(false), "{b:?}");
        let road = b.plain_road_distance.unwrap_or(f64::NAN);
        // The road band y 0-5 is 5/7.85 of the diagonal, all of it at x < 6.5.
        let expected = 5.0 / 7.85 * 7.5_f64.hypot(7.85);
        assert!((road - expected).abs() < 0.06, "{road} {b:?}");
        let v = verdict(Family::Crosswalk, &b, true, 0);
        assert!(
            !v.behaved
                && v.failures
                    .iter()
                    .any(|f| f.contains("outside the crosswalk")),
            "{v:?}"
        );

        // On the zebra, straight across.
        let zebra = timed(
            &[
                (0.0, -1.25),
                (7.0, -1.25),
                (8.0, -0.25),
                (8.0, 5.25),
                (7.5, 6.6),
            ],
            0.3,
        );
        let b = behaviour(&s, &zebra, None);
        assert_eq!(b.plain_road_distance, Some(0.0));
        assert_eq!(b.crossed_on_crosswalk, Some(true), "{b:?}");
        assert!(b.preferred_share.unwrap_or(0.0) > 0.0);
        assert!(verdict(Family::Crosswalk, &b, true, 0).behaved);

        // Crossing on the zebra with a swerve off its edge onto the road
        // and back: 0.2 m of road is allowed, 0.5 m is not.
        for (clip, ok) in [(0.2, true), (0.5, false)] {
            let e = 6.5 - 0.5 * clip;
            let path = timed(
                &[
                    (0.0, -1.25),
                    (7.0, -1.25),
                    (7.0, 1.0),
                    (e, 1.0),
                    (7.0, 1.0),
                    (7.0, 6.0),
                ],
                0.3,
            );
            let b = behaviour(&s, &path, None);
            let road = b.plain_road_distance.unwrap_or(f64::NAN);
            assert!((road - clip).abs() < 0.06, "{clip}: {b:?}");
            assert_eq!(b.crossed_on_crosswalk, Some(ok), "{clip}: {b:?}");
        }

        // Along the sidewalk and back onto the road, never across.
        let along = timed(&[(0.0, -1.25), (8.0, -1.25), (8.0, 2.0)], 0.3);
        let b = behaviour(&s, &along, None);
        assert_eq!(b.crossed_road, Some(false));
        assert_eq!(b.crossed_on_crosswalk, Some(false));
        let v = verdict(Family::Crosswalk, &b, true, 0);
        assert!(
            v.failures.iter().any(|f| f == "did not cross the road"),
            "{v:?}"
        );
    }

    #[test]
    fn degenerate_trajectories() {
        let s = hall_with_group();
        assert_eq!(
            behaviour(&s, &[], None),
            Behaviour {
                trajectory_length: 0.0,
                preferred_share: None,
                forbidden_time: 0.0,
                forbidden_distance: 0.0,
                plain_road_distance: None,
                crossed_road: None,
                crossed_on_crosswalk: None,
                group_passes: 0,
                closest_person: None,
            }
        );
        let one = [TimedPoint {
            t: 0.0,
            position: (6.0, 0.0),
        }];
        let b = behaviour(&s, &one, Some(f64::NAN));
        assert!((b.closest_person.unwrap_or(f64::NAN) - 0.65).abs() < 1e-9);
        let nan = [
            TimedPoint {
                t: 0.0,
                position: (f64::NAN, 0.0),
            },
            TimedPoint {
                t: 1.0,
                position: (1.0, 0.0),
            },
        ];
        assert_eq!(behaviour(&s, &nan, None).trajectory_length, 0.0);
        // A robot standing still in a forbidden box.
        let s = hall_with_forbidden_box();
        let still = [
            TimedPoint {
                t: 0.0,
                position: (5.0, 0.0),
            },
            TimedPoint {
                t: 3.0,
                position: (5.0, 0.0),
            },
        ];
        let b = behaviour(&s, &still, None);
        assert_eq!((b.forbidden_distance, b.forbidden_time), (0.0, 3.0));
        assert_eq!(b.preferred_share, Some(0.0));
    }

    /// The careful human's route of every built-in scenario, driven at
    /// 0.3 m/s, behaves by the rule (the thresholds do not fail the route
    /// the scenario's author drew as the careful way).
    #[test]
    fn every_reference_route_behaves() {
        for (name, s) in crate::try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}")) {
            let route = timed(&line_through(s.reference_route()), 0.3);
            let b = behaviour(&s, &route, None);
            let v = verdict(s.family(), &b, true, 0);
            assert!(v.behaved, "{name}: {v:?} {b:?}");
        }
    }

    /// A polyline as points 0.1 m apart.
    fn line_through(points: &[P2]) -> Vec<P2> {
        let mut out: Vec<P2> = Vec::new();
        for w in points.windows(2) {
            let seg = line(w[0], w[1], 0.1);
            out.extend(seg.into_iter().skip(usize::from(!out.is_empty())));
        }
        out
    }
}
