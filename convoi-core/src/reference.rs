//! Reference paths (sections IV-C to IV-E): stored in the odom frame with the
//! pose the image was captured from, seen in the robot frame every control
//! cycle, and extrapolated along a fitted line.

use crate::frames::Pose2;
use nalgebra::Point2;

/// A reference path 𝒯_ref in the odom frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePath {
    /// Waypoints, odom frame, in the order the VLM gave them (extrapolated points appended).
    pub points: Vec<(f64, f64)>,
    /// The robot's odom pose when the marked image was captured.
    pub capture_pose: Pose2,
    /// The context the path was chosen for.
    pub context: String,
    /// How many points were added by extrapolation.
    pub extrapolated: usize,
}

impl ReferencePath {
    /// A path from robot-frame marker points seen from `capture_pose` (odom frame).
    pub fn from_robot_frame(
        points: &[(f64, f64)],
        capture_pose: Pose2,
        context: impl Into<String>,
    ) -> Self {
        Self {
            points: points
                .iter()
                .map(|&(x, y)| {
                    let p = capture_pose.transform_point(Point2::new(x, y));
                    (p.x, p.y)
                })
                .collect(),
            capture_pose,
            context: context.into(),
            extrapolated: 0,
        }
    }

    /// The points in the frame of a robot at odom pose `robot`, into `out` (cleared first).
    pub fn in_robot_frame(&self, robot: Pose2, out: &mut Vec<(f64, f64)>) {
        out.clear();
        out.extend(self.points.iter().map(|&(x, y)| {
            let p = robot.inverse_transform_point(Point2::new(x, y));
            (p.x, p.y)
        }));
    }

    /// dist((x_ref,last, y_ref,last)) from the robot at odom pose `robot`.
    pub fn last_point_distance(&self, robot: Pose2) -> Option<f64> {
        self.points
            .last()
            .map(|&(x, y)| (x - robot.x).hypot(y - robot.y))
    }

    /// Whether the path lies behind the robot at odom pose `robot` on its
    /// way to `goal` (odom frame): no point of its remaining part, from the
    /// point nearest the robot to the last, lies ahead of the robot (x > 0
    /// in the robot frame, the side it faces: the planner's reference term,
    /// eq. 6, follows the nearest such point, so it has nothing to follow)
    /// nor, with a goal, toward the goal from the robot ((p − robot) ·
    /// (goal − robot) > 0: following it would lead away from the goal). The
    /// segments between the points lie behind too. A robot that a path
    /// turned round, the path still between it and the goal, is not behind
    /// it. `false` for an empty path.
    pub fn lies_behind(&self, robot: Pose2, goal: Option<(f64, f64)>) -> bool {
        let nearest = self
            .points
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| (i, (x - robot.x).hypot(y - robot.y)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
        let Some(nearest) = nearest else {
            return false;
        };
        // (A point that is not a number is not ahead either.)
        !self.points[nearest..].iter().any(|&(x, y)| {
            let toward_goal = goal.is_some_and(|(gx, gy)| {
                (x - robot.x) * (gx - robot.x) + (y - robot.y) * (gy - robot.y) > 0.0
            });
            toward_goal || robot.inverse_transform_point(Point2::new(x, y)).x > 0.0
        })
    }

    /// The extrapolated point (odom frame): a least-squares line through the
    /// points (their principal axis, oriented from the capture position toward
    /// the last point), extended `distance` beyond the last point's projection on it.
    /// `None` for an empty path.
    pub fn extrapolate(&self, distance: f64) -> Option<(f64, f64)> {
        let (dir, anchor) = self.fitted_line()?;
        Some((anchor.0 + distance * dir.0, anchor.1 + distance * dir.1))
    }

    /// [`Self::extrapolate`] on the way to a goal (odom frame). The line is
    /// extended by `distance`, but never past the goal's foot on it, and on
    /// the last stretch (the goal within 2 × `distance` of the last point) no
    /// farther than where a 45° cut to the goal begins (its distance along
    /// the line less its distance beside it): a path down a corridor does not
    /// overshoot the goal and curl back. When the line has nothing left to
    /// give there, the path bends toward the goal for up to `distance` (which
    /// the caller's free, seen and paved checks still judge). Refused when
    /// the new point would be no nearer the goal than the last one, and when
    /// the goal lies beside the line farther away: the way on is a turn,
    /// which the VLM is asked for.
    pub fn extrapolate_toward(
        &self,
        distance: f64,
        goal: Option<(f64, f64)>,
    ) -> Result<Extension, ExtrapolationRefusal> {
        let (dir, anchor) = self.fitted_line().ok_or(ExtrapolationRefusal::EmptyPath)?;
        let Some(goal) = goal else {
            return Ok(Extension {
                point: (anchor.0 + distance * dir.0, anchor.1 + distance * dir.1),
                toward_goal: false,
            });
        };
        let last = self.points.last().copied().unwrap_or(anchor);
        let (along, beside) = along_and_beside(anchor, dir, goal);
        let to_goal = (goal.0 - last.0).hypot(goal.1 - last.1);
        // Far from the goal, no farther than abreast of it; on the last
        // stretch, no farther than where the 45° cut to it begins.
        let near = to_goal <= 2.0 * distance;
        let step = distance.min(if near { along - beside } else { along });
        let extension = if step >= 0.25 * distance {
            Extension {
                point: (anchor.0 + step * dir.0, anchor.1 + step * dir.1),
                toward_goal: false,
            }
        } else if along > 0.0 && to_goal <= 2.0 * distance && to_goal > 1e-9 {
            let s = distance.min(to_goal) / to_goal;
            Extension {
                point: (
                    last.0 + s * (goal.0 - last.0),
                    last.1 + s * (goal.1 - last.1),
                ),
                toward_goal: true,
            }
        } else if along > 0.0 {
            return Err(ExtrapolationRefusal::GoalBesideTheLine);
        } else {
            return Err(ExtrapolationRefusal::AwayFromGoal);
        };
        let (px, py) = extension.point;
        if (px - goal.0).hypot(py - goal.1) >= to_goal {
            return Err(ExtrapolationRefusal::AwayFromGoal);
        }
        Ok(extension)
    }

    /// Ends a path that runs past the goal (odom frame) where a 45° cut to
    /// the goal begins, as [`Self::extrapolate_toward`] ends its points: when
    /// the goal's foot lies inside the last segment, the goal no farther
    /// than `distance` beside it and the last point within 2 × `distance` of
    /// the goal, the last point moves back along the segment to the foot
    /// less the goal's distance beside it (at most to the segment's start).
    /// The VLM picks from a lattice `distance` apart, so its last marker can
    /// lie up to that far past the goal; followed to its end, the robot
    /// overshoots and curls back. Returns the point it replaced.
    pub fn stop_short_of_goal(&mut self, distance: f64, goal: (f64, f64)) -> Option<(f64, f64)> {
        let last = *self.points.last()?;
        let start = match self.points.len() {
            1 => (self.capture_pose.x, self.capture_pose.y),
            n => self.points[n - 2],
        };
        let length = (last.0 - start.0).hypot(last.1 - start.1);
        let dir = unit((last.0 - start.0, last.1 - start.1))?;
        let (along, beside) = along_and_beside(start, dir, goal);
        let to_goal = (goal.0 - last.0).hypot(goal.1 - last.1);
        let past_the_goal = along > 0.0 && along < length;
        if !past_the_goal || beside > distance || to_goal > 2.0 * distance {
            return None;
        }
        let cut = (along - beside).max(0.0);
        let end = (start.0 + cut * dir.0, start.1 + cut * dir.1);
        if let Some(p) = self.points.last_mut() {
            *p = end;
        }
        Some(last)
    }

    /// The direction the path leads in (odom frame, radians): its fitted
    /// line's, as [`Self::extrapolate`] extends it. `None` for an empty path
    /// or one without a direction.
    pub fn heading(&self) -> Option<f64> {
        self.fitted_line().map(|((dx, dy), _)| dy.atan2(dx))
    }

    /// The fitted line: its unit direction and the last point's projection on it.
    fn fitted_line(&self) -> Option<((f64, f64), (f64, f64))> {
        let last = *self.points.last()?;
        let origin = (self.capture_pose.x, self.capture_pose.y);
        let (mx, my) = crate::metrics::mean_point(&self.points)?;
        if self.points.len() < 2 {
            return Some((unit((last.0 - origin.0, last.1 - origin.1))?, last));
        }
        // Principal axis of the 2×2 scatter matrix.
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for &(x, y) in &self.points {
            let (dx, dy) = (x - mx, y - my);
            sxx += dx * dx;
            sxy += dx * dy;
            syy += dy * dy;
        }
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let mut d = (angle.cos(), angle.sin());
        if sxx + syy < 1e-12 {
            d = unit((last.0 - origin.0, last.1 - origin.1))?;
        }
        // Orient along the path's progress: from its first point (or the robot) to its last.
        let first = if (last.0 - self.points[0].0).hypot(last.1 - self.points[0].1) > 1e-9 {
            self.points[0]
        } else {
            origin
        };
        if d.0 * (last.0 - first.0) + d.1 * (last.1 - first.1) < 0.0 {
            d = (-d.0, -d.1);
        }
        let t = (last.0 - mx) * d.0 + (last.1 - my) * d.1;
        Some((d, (mx + t * d.0, my + t * d.1)))
    }
}

/// A point [`ReferencePath::extrapolate_toward`] adds to the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extension {
    /// The new point, odom frame.
    pub point: (f64, f64),
    /// Whether it bends toward the goal (the last stretch) rather than
    /// following the fitted line.
    pub toward_goal: bool,
}

/// Why [`ReferencePath::extrapolate_toward`] gave no point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExtrapolationRefusal {
    /// The path has no points.
    EmptyPath,
    /// The line leads away from the goal (the crossing, the turn, the detour lie ahead).
    AwayFromGoal,
    /// The goal lies beside the line, farther than the last stretch: the
    /// way on is a turn.
    GoalBesideTheLine,
}

impl ExtrapolationRefusal {
    /// The words the decision stream gives for it.
    pub fn describe(self) -> &'static str {
        match self {
            Self::EmptyPath => "empty path",
            Self::AwayFromGoal => "leads away from the goal",
            Self::GoalBesideTheLine => "the goal is beside the line: a turn lies ahead",
        }
    }
}

/// Where `point` lies from the line through `origin` along the unit `dir`:
/// its foot's distance along the line (negative behind `origin`) and its
/// distance beside it. The 45° cut to a goal begins `along − beside` along.
fn along_and_beside(origin: (f64, f64), dir: (f64, f64), point: (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (point.0 - origin.0, point.1 - origin.1);
    (dx * dir.0 + dy * dir.1, (dx * dir.1 - dy * dir.0).abs())
}

fn unit(v: (f64, f64)) -> Option<(f64, f64)> {
    let n = v.0.hypot(v.1);
    (n > 1e-9).then(|| (v.0 / n, v.1 / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_stays_put_in_the_world_while_the_robot_moves() {
        let capture = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let path = ReferencePath::from_robot_frame(&[(2.5, 0.0), (5.0, -1.0)], capture, "corridor");
        // Robot-frame (2.5, 0) ahead of a robot facing +y at (1, 2) is odom (1, 4.5).
        assert!((path.points[0].0 - 1.0).abs() < 1e-12 && (path.points[0].1 - 4.5).abs() < 1e-12);
        let mut out = Vec::new();
        path.in_robot_frame(Pose2::new(1.0, 3.0, std::f64::consts::FRAC_PI_2), &mut out);
        assert!((out[0].0 - 1.5).abs() < 1e-12 && out[0].1.abs() < 1e-12);
        assert!(
            (path.last_point_distance(Pose2::new(1.0, 3.0, 0.0)).unwrap() - (1.0f64 + 16.0).sqrt())
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn a_path_lies_behind_when_nothing_from_its_nearest_point_on_is_ahead() {
        use std::f64::consts::PI;
        // Out along x to 7.5, back to 5 (a zig-zag answer); the goal on at x = 20.
        let path = ReferencePath::from_robot_frame(
            &[(2.5, 0.0), (7.5, 0.0), (5.0, 1.0)],
            Pose2::default(),
            "corridor",
        );
        let goal = Some((20.0, 0.0));
        for g in [None, goal] {
            // Ahead of a robot at its start, facing along it.
            assert!(!path.lies_behind(Pose2::new(0.5, 0.0, 0.0), g));
            // Past its last point (6.5 m from it), facing on: behind.
            assert!(path.lies_behind(Pose2::new(11.5, 0.0, 0.0), g));
            // Only the part from the nearest point on counts: at (5.5, 1)
            // facing +x the far point (7.5, 0) is ahead, but what is left of
            // the path, (5, 1), is behind.
            assert!(path.lies_behind(Pose2::new(5.5, 1.0, 0.0), g));
            assert!(!path.lies_behind(Pose2::new(4.5, 1.0, 0.0), g));
        }
        // Turned round toward it: ahead of the robot, so not behind...
        assert!(!path.lies_behind(Pose2::new(11.5, 0.0, PI), None));
        assert!(!path.lies_behind(Pose2::new(11.5, 0.0, PI), goal));
        // ...and a robot the path turned round, the path still between it
        // and the goal, has not left it behind.
        assert!(!path.lies_behind(Pose2::new(0.5, 0.0, PI), goal));
        assert!(path.lies_behind(Pose2::new(0.5, 0.0, PI), None));
        // A point beside the robot (x = 0, abreast on the way to the goal) is not ahead.
        let single = ReferencePath::from_robot_frame(&[(5.0, 0.0)], Pose2::default(), "c");
        assert!(single.lies_behind(Pose2::new(5.0, -3.0, 0.0), Some((5.0, -20.0))));
        assert!(!single.lies_behind(Pose2::new(4.9, -3.0, 0.0), Some((5.0, -20.0))));
        let empty = ReferencePath::from_robot_frame(&[], Pose2::default(), "corridor");
        assert!(!empty.lies_behind(Pose2::default(), goal));
        let nan = ReferencePath::from_robot_frame(&[(f64::NAN, 0.0)], Pose2::default(), "c");
        assert!(nan.lies_behind(Pose2::default(), goal));
    }

    #[test]
    fn extrapolation_extends_the_fitted_line() {
        let path = ReferencePath {
            points: vec![(2.0, 0.9), (4.0, 1.1), (6.0, 0.9), (8.0, 1.1)],
            capture_pose: Pose2::default(),
            context: "corridor".into(),
            extrapolated: 0,
        };
        let (x, y) = path.extrapolate(2.5).unwrap();
        // Least squares: slope 0.02 through (5, 1), so y(10.5) = 1.11.
        assert!(
            (y - 1.11).abs() < 0.01 && (x - 10.5).abs() < 0.01,
            "({x}, {y})"
        );
        // A single point extends along the line from the robot through it.
        let one = ReferencePath {
            points: vec![(3.0, 4.0)],
            ..path.clone()
        };
        let (x, y) = one.extrapolate(5.0).unwrap();
        assert!((x - 6.0).abs() < 1e-12 && (y - 8.0).abs() < 1e-12);
        // A path walked toward the robot extends toward it, not away.
        let back = ReferencePath {
            points: vec![(8.0, 0.0), (6.0, 0.0)],
            ..path
        };
        assert!(back.extrapolate(1.0).unwrap().0 < 6.0);
    }

    #[test]
    fn extrapolation_toward_a_goal_cuts_the_corner_instead_of_overshooting() {
        let path = ReferencePath {
            points: vec![(2.5, 1.0), (5.0, 1.0), (7.5, 1.0), (10.0, 1.0)],
            capture_pose: Pose2::default(),
            context: "terrain".into(),
            extrapolated: 2,
        };
        let at = |e: Result<Extension, ExtrapolationRefusal>, x: f64, y: f64, bent: bool| {
            let e = e.unwrap();
            assert!(
                (e.point.0 - x).abs() < 1e-9
                    && (e.point.1 - y).abs() < 1e-9
                    && e.toward_goal == bent,
                "{e:?}, expected ({x}, {y}) bent {bent}"
            );
        };
        // Far from the goal: the full d_row along the line, but not past its foot.
        at(
            path.extrapolate_toward(2.5, Some((30.0, 3.0))),
            12.5,
            1.0,
            false,
        );
        at(
            path.extrapolate_toward(2.5, Some((11.0, 8.0))),
            11.0,
            1.0,
            false,
        );
        // The goal 4 m on and 2 m aside: straight on for 2 m, where the 45°
        // cut to it begins.
        at(
            path.extrapolate_toward(2.5, Some((14.0, 3.0))),
            12.0,
            1.0,
            false,
        );
        // From there the last stretch bends toward it, d_row at most.
        let mut on = path.clone();
        on.points.push((12.0, 1.0));
        let s = 2.5 / 8.0f64.sqrt();
        at(
            on.extrapolate_toward(2.5, Some((14.0, 3.0))),
            12.0 + 2.0 * s,
            1.0 + 2.0 * s,
            true,
        );
        // Within d_row: the goal itself.
        at(
            on.extrapolate_toward(2.5, Some((13.0, 2.0))),
            13.0,
            2.0,
            true,
        );
        // Beside the line and far: a turn, for the VLM.
        assert_eq!(
            on.extrapolate_toward(2.5, Some((12.3, 9.0))),
            Err(ExtrapolationRefusal::GoalBesideTheLine)
        );
        // Behind: away from it.
        assert_eq!(
            path.extrapolate_toward(2.5, Some((3.0, -2.0))),
            Err(ExtrapolationRefusal::AwayFromGoal)
        );
        // No goal: the plain extrapolation.
        at(path.extrapolate_toward(2.5, None), 12.5, 1.0, false);
        let empty = ReferencePath {
            points: vec![],
            ..path
        };
        assert_eq!(
            empty.extrapolate_toward(2.5, Some((1.0, 1.0))),
            Err(ExtrapolationRefusal::EmptyPath)
        );
    }

    #[test]
    fn an_answer_past_the_goal_ends_where_the_45_degree_cut_begins() {
        // detour_left's last answer: over the barricade, then down to a
        // marker 1.6 m past the goal (11, 0) in x and 1.2 m beside it.
        let mut path = ReferencePath {
            points: vec![(8.52, 3.53), (12.63, 1.22)],
            capture_pose: Pose2::new(8.0, 3.0, 0.0),
            context: "detour".into(),
            extrapolated: 0,
        };
        let replaced = path.stop_short_of_goal(2.5, (11.0, 0.0));
        assert_eq!(replaced, Some((12.63, 1.22)));
        let end = path.points[1];
        // On the segment, as far from the goal's foot as the goal is beside it.
        let (dx, dy): (f64, f64) = (12.63 - 8.52, 1.22 - 3.53);
        let len = dx.hypot(dy);
        let (ux, uy) = (dx / len, dy / len);
        let along = (11.0 - 8.52) * ux + (0.0 - 3.53) * uy;
        let beside = ((11.0 - 8.52) * uy - (0.0 - 3.53) * ux).abs();
        let foot = (8.52 + along * ux, 3.53 + along * uy);
        assert!(((end.0 - foot.0).hypot(end.1 - foot.1) - beside).abs() < 1e-9);
        assert!(
            ((end.0 - 8.52) * uy - (end.1 - 3.53) * ux).abs() < 1e-9,
            "on the segment"
        );
        assert!(end.0 < 11.0, "no longer past the goal: {end:?}");
        // The first point stays.
        assert_eq!(path.points[0], (8.52, 3.53));
    }

    #[test]
    fn a_path_that_stops_before_the_goal_or_passes_it_far_away_is_left_alone() {
        let path = |points: Vec<(f64, f64)>| ReferencePath {
            points,
            capture_pose: Pose2::new(0.0, 0.0, 0.0),
            context: "corridor".into(),
            extrapolated: 0,
        };
        // Stops short of the goal: its foot lies beyond the last point.
        let mut short = path(vec![(2.5, 0.0), (5.0, 0.0)]);
        assert_eq!(short.stop_short_of_goal(2.5, (8.0, 0.5)), None);
        assert_eq!(short.points, vec![(2.5, 0.0), (5.0, 0.0)]);
        // Passes the goal more than d_row beside it: a turn the VLM chose.
        let mut wide = path(vec![(2.5, 0.0), (7.5, 0.0)]);
        assert_eq!(wide.stop_short_of_goal(2.5, (5.0, 3.0)), None);
        // Runs far past it: the last point is not on the last stretch.
        let mut long = path(vec![(2.5, 0.0), (12.5, 0.0)]);
        assert_eq!(long.stop_short_of_goal(2.5, (5.0, 0.5)), None);
        // One point past the goal: the segment runs from the capture pose.
        let mut one = path(vec![(5.0, 0.0)]);
        assert_eq!(one.stop_short_of_goal(2.5, (4.0, 0.5)), Some((5.0, 0.0)));
        assert!((one.points[0].0 - 3.5).abs() < 1e-9 && one.points[0].1.abs() < 1e-9);
        // No points: nothing to do.
        assert_eq!(path(vec![]).stop_short_of_goal(2.5, (1.0, 0.0)), None);
    }
}
