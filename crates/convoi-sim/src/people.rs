//! Pedestrians: walkers that follow their waypoints at a fixed speed (and wait
//! rather than walk into the robot), and standing groups that do not move.

use crate::geometry::{P2, polyline_length, polyline_point_at};
use crate::scenario::{Scenario, WalkMode, Walker};

/// Space a walker keeps from the robot's footprint when it waits, metres.
const COURTESY_GAP: f64 = 0.15;

/// A person at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Person {
    /// Centre, world frame.
    pub position: P2,
    /// Velocity, m/s, world frame.
    pub velocity: P2,
    /// Body radius, metres.
    pub radius: f64,
    /// Height, metres.
    pub height: f64,
    /// Shirt colour.
    pub color: [u8; 3],
    /// The index of the standing group this person belongs to, if any.
    pub group: Option<usize>,
}

/// Where each walker is along its path.
#[derive(Debug, Clone)]
pub(crate) struct Crowd {
    walkers: Vec<WalkerState>,
}

#[derive(Debug, Clone)]
struct WalkerState {
    spec: Walker,
    /// The path actually walked (closed for loops).
    path: Vec<P2>,
    length: f64,
    /// Metres walked so far.
    walked: f64,
    velocity: P2,
}

/// Position along a walker's path after walking `s` metres.
pub(crate) fn walker_position(path: &[P2], length: f64, mode: WalkMode, s: f64) -> P2 {
    if length <= 0.0 {
        return path.first().copied().unwrap_or((0.0, 0.0));
    }
    let along = match mode {
        WalkMode::Once => s.min(length),
        WalkMode::Loop => s.rem_euclid(length),
        WalkMode::BackAndForth => {
            let m = s.rem_euclid(2.0 * length);
            if m <= length { m } else { 2.0 * length - m }
        }
    };
    polyline_point_at(path, along).0
}

impl Crowd {
    pub(crate) fn new(scenario: &Scenario) -> Crowd {
        let walkers = scenario
            .walkers()
            .iter()
            .map(|w| {
                let mut path = w.path.clone();
                if w.mode == WalkMode::Loop
                    && let Some(&first) = path.first()
                {
                    path.push(first);
                }
                let length = polyline_length(&path);
                WalkerState {
                    spec: w.clone(),
                    path,
                    length,
                    walked: 0.0,
                    velocity: (0.0, 0.0),
                }
            })
            .collect();
        Crowd { walkers }
    }

    /// Moves every walker by `dt` at sim time `time`; a walker whose next
    /// position would come within reach of the robot (a disc of
    /// `robot_radius` at `robot`) waits instead.
    pub(crate) fn step(&mut self, time: f64, dt: f64, robot: P2, robot_radius: f64) {
        for w in &mut self.walkers {
            let here = walker_position(&w.path, w.length, w.spec.mode, w.walked);
            w.velocity = (0.0, 0.0);
            // Only the part of the step after the start delay counts.
            let walking = time + dt - time.max(w.spec.start_delay);
            if walking <= 1e-9 {
                continue;
            }
            let next_walked = w.walked + w.spec.speed * walking;
            let next = walker_position(&w.path, w.length, w.spec.mode, next_walked);
            if w.spec.stop_for_robot {
                let reach = w.spec.radius + robot_radius + COURTESY_GAP;
                let d_next = (next.0 - robot.0).hypot(next.1 - robot.1);
                let d_here = (here.0 - robot.0).hypot(here.1 - robot.1);
                if d_next < reach && d_next <= d_here {
                    continue;
                }
            }
            w.walked = next_walked;
            w.velocity = ((next.0 - here.0) / dt, (next.1 - here.1) / dt);
        }
    }

    /// Everyone: the walkers, then the members of each standing group.
    pub(crate) fn people(&self, scenario: &Scenario) -> Vec<Person> {
        let mut out: Vec<Person> = self
            .walkers
            .iter()
            .map(|w| Person {
                position: walker_position(&w.path, w.length, w.spec.mode, w.walked),
                velocity: w.velocity,
                radius: w.spec.radius,
                height: w.spec.height,
                color: w.spec.color,
                group: None,
            })
            .collect();
        const SHIRTS: [[u8; 3]; 5] = [
            [60, 110, 180],
            [190, 70, 60],
            [90, 150, 90],
            [210, 170, 60],
            [130, 80, 150],
        ];
        for (gi, g) in scenario.groups().iter().enumerate() {
            for (mi, &m) in g.members.iter().enumerate() {
                out.push(Person {
                    position: m,
                    velocity: (0.0, 0.0),
                    radius: g.radius,
                    height: g.height,
                    color: SHIRTS[(gi + mi) % SHIRTS.len()],
                    group: Some(gi),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_walk_their_paths() {
        let path = [(0.0, 0.0), (4.0, 0.0)];
        assert_eq!(walker_position(&path, 4.0, WalkMode::Once, 6.0), (4.0, 0.0));
        assert_eq!(
            walker_position(&path, 4.0, WalkMode::BackAndForth, 6.0),
            (2.0, 0.0)
        );
        let closed = [(0.0, 0.0), (4.0, 0.0), (0.0, 0.0)];
        assert_eq!(
            walker_position(&closed, 8.0, WalkMode::Loop, 9.0),
            (1.0, 0.0)
        );
    }
}
