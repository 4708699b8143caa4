//! The world's solid things as parry2d shapes: walls and obstacle outlines as
//! polylines (one per body for contacts, one for all of them for the lidar),
//! people as balls, and the robot's footprint.

use crate::geometry::P2;
use crate::people::Person;
use crate::scenario::Scenario;
use convoi_core::config::RobotSection;
use convoi_core::frames::Pose2;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{Ray, RayCast, distance, intersection_test};
use parry2d_f64::shape::{Ball, ConvexPolygon, Polyline, Shape};

/// What the robot can touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Body {
    /// `wall[i]` of the scenario.
    Wall(usize),
    /// `obstacle[i]` of the scenario.
    Obstacle(usize),
    /// The i-th person of [`crate::World::people`].
    Person(usize),
}

/// The robot's footprint.
#[derive(Clone)]
pub(crate) enum Footprint {
    Disc(Ball),
    Polygon(ConvexPolygon),
}

impl Footprint {
    pub(crate) fn from_robot(robot: &RobotSection) -> Footprint {
        if let Some(pts) = &robot.footprint {
            let v: Vec<Vector> = pts.iter().map(|p| Vector::new(p[0], p[1])).collect();
            if let Some(poly) = ConvexPolygon::from_convex_hull(&v) {
                return Footprint::Polygon(poly);
            }
        }
        Footprint::Disc(Ball::new(robot.radius))
    }

    fn shape(&self) -> &dyn Shape {
        match self {
            Footprint::Disc(b) => b,
            Footprint::Polygon(p) => p,
        }
    }
}

/// Pose of a parry shape at a world pose.
pub(crate) fn parry_pose(p: Pose2) -> Pose {
    Pose::new(Vector::new(p.x, p.y), p.yaw)
}

/// Walls and obstacles.
#[derive(Clone)]
pub(crate) struct StaticBodies {
    /// Every wall segment and obstacle edge, for ray casts.
    all: Option<Polyline>,
    /// One polyline per body, for contacts.
    bodies: Vec<(Body, Polyline)>,
}

fn polyline(points: &[P2], closed: bool) -> Polyline {
    let v: Vec<Vector> = points.iter().map(|p| Vector::new(p.0, p.1)).collect();
    let n = v.len() as u32;
    let mut idx: Vec<[u32; 2]> = (0..n.saturating_sub(1)).map(|i| [i, i + 1]).collect();
    if closed && n >= 3 {
        idx.push([n - 1, 0]);
    }
    Polyline::new(v, Some(idx))
}

impl StaticBodies {
    pub(crate) fn new(s: &Scenario) -> StaticBodies {
        let mut bodies = Vec::new();
        let mut verts = Vec::new();
        let mut idx = Vec::new();
        let mut add = |points: &[P2], closed: bool| {
            let base = verts.len() as u32;
            verts.extend(points.iter().map(|p| Vector::new(p.0, p.1)));
            let n = points.len() as u32;
            idx.extend((0..n.saturating_sub(1)).map(|i| [base + i, base + i + 1]));
            if closed && n >= 3 {
                idx.push([base + n - 1, base]);
            }
        };
        for (i, w) in s.walls().iter().enumerate() {
            add(&w.points, false);
            bodies.push((Body::Wall(i), polyline(&w.points, false)));
        }
        for (i, o) in s.obstacles().iter().enumerate() {
            add(o.polygon.points(), true);
            bodies.push((Body::Obstacle(i), polyline(o.polygon.points(), true)));
        }
        let all = (!idx.is_empty()).then(|| Polyline::new(verts, Some(idx)));
        StaticBodies { all, bodies }
    }

    /// Distance along the ray (unit `dir`) to the first wall or obstacle edge, up to `max`.
    pub(crate) fn cast(&self, origin: P2, dir: P2, max: f64) -> Option<f64> {
        let ray = Ray::new(Vector::new(origin.0, origin.1), Vector::new(dir.0, dir.1));
        self.all
            .as_ref()?
            .cast_ray(&Pose::IDENTITY, &ray, max, true)
    }

    /// Distance from the footprint at `pose` to a wall or obstacle (infinite for people).
    pub(crate) fn distance_to(&self, footprint: &Footprint, pose: Pose2, body: Body) -> f64 {
        self.bodies
            .iter()
            .find(|(b, _)| *b == body)
            .and_then(|(_, shape)| {
                distance(&parry_pose(pose), footprint.shape(), &Pose::IDENTITY, shape)
                    .ok()
                    .map(|d| d.distance)
            })
            .unwrap_or(f64::INFINITY)
    }

    /// The walls and obstacles the footprint touches at `pose`.
    pub(crate) fn touching(&self, footprint: &Footprint, pose: Pose2, s: &Scenario) -> Vec<Body> {
        let fp = parry_pose(pose);
        let mut out = Vec::new();
        for (body, shape) in &self.bodies {
            let hit = intersection_test(&fp, footprint.shape(), &Pose::IDENTITY, shape)
                .map(|r| r.intersecting)
                .unwrap_or(false);
            // A footprint entirely inside an obstacle touches no edge but is in it.
            let inside = matches!(body, Body::Obstacle(i)
                if s.obstacles()[*i].polygon.contains((pose.x, pose.y)));
            if hit || inside {
                out.push(*body);
            }
        }
        out
    }
}

/// Distance along the ray to person `p`, up to `max`.
pub(crate) fn cast_person(p: &Person, origin: P2, dir: P2, max: f64) -> Option<f64> {
    let ray = Ray::new(Vector::new(origin.0, origin.1), Vector::new(dir.0, dir.1));
    Ball::new(p.radius).cast_ray(
        &Pose::translation(p.position.0, p.position.1),
        &ray,
        max,
        true,
    )
}

/// The people the footprint touches at `pose`.
pub(crate) fn touching_people(footprint: &Footprint, pose: Pose2, people: &[Person]) -> Vec<Body> {
    let fp = parry_pose(pose);
    people
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            intersection_test(
                &fp,
                footprint.shape(),
                &Pose::translation(p.position.0, p.position.1),
                &Ball::new(p.radius),
            )
            .map(|r| r.intersecting)
            .unwrap_or(false)
        })
        .map(|(i, _)| Body::Person(i))
        .collect()
}

/// Distance from the footprint at `pose` to person `p`.
pub(crate) fn distance_to_person(footprint: &Footprint, pose: Pose2, p: &Person) -> f64 {
    distance(
        &parry_pose(pose),
        footprint.shape(),
        &Pose::translation(p.position.0, p.position.1),
        &Ball::new(p.radius),
    )
    .map_or(f64::INFINITY, |d| d.distance)
}
