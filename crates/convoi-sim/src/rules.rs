//! What the stand-in VLM may know of the world: the rules a careful person
//! follows, not the answer.
//!
//! [`RulesView`] is the only way into the world the ground-truth annotator
//! has. It shows the ground (acceptable or not), walls, obstacles, people,
//! groups, the scenario's behaviour regions (`[[behaviour]]`: preferred and
//! forbidden ground) and the goal. It has no way to the scenario's reference
//! route, which stands in for the paper's teleoperated path and which Table
//! II measures the robot against: an annotator that read it would be close to
//! it by construction. The world is a private field of this module, so the
//! annotator's code cannot reach past the view
//! (`tests/annotator.rs::its_answers_do_not_depend_on_the_reference_route`
//! checks the same from outside).

use crate::World;
use crate::geometry::P2;
use crate::people::Person;
use crate::scenario::BehaviourKind;

/// Step when sampling a segment against behaviour regions, metres.
const SAMPLE_STEP: f64 = 0.1;

/// The rules of the world, without its reference route.
#[derive(Clone, Copy)]
pub struct RulesView<'a> {
    world: &'a World,
}

impl std::fmt::Debug for RulesView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RulesView")
            .field("scenario", &self.world.scenario().name())
            .finish_non_exhaustive()
    }
}

impl<'a> RulesView<'a> {
    /// The rules of `world`.
    pub fn of(world: &'a World) -> RulesView<'a> {
        RulesView { world }
    }

    /// The goal, world frame.
    pub fn goal(&self) -> P2 {
        self.world.scenario().goal()
    }

    /// Whether a careful person would drive over `(x, y)` now: acceptable
    /// terrain, in no obstacle, wall or person (walkers where they are now).
    pub fn is_acceptable_now(&self, x: f64, y: f64) -> bool {
        self.world.is_acceptable_now(x, y)
    }

    /// Distance to the nearest wall, obstacle or standing person, metres.
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        self.world.scenario().clearance(x, y)
    }

    /// The people where they are now.
    pub fn people(&self) -> &'a [Person] {
        self.world.people()
    }

    /// Whether the segment a–b crosses a wall or an obstacle.
    pub fn segment_blocked(&self, a: P2, b: P2) -> bool {
        self.world.scenario().segment_blocked(a, b)
    }

    /// Whether the segment a–b passes between the members of a group.
    pub fn passes_between_group(&self, a: P2, b: P2) -> bool {
        self.world.scenario().passes_between_group(a, b)
    }

    /// Metres of unacceptable ground along a–b.
    pub fn unacceptable_length(&self, a: P2, b: P2) -> f64 {
        self.world.scenario().unacceptable_length(a, b)
    }

    /// Whether the scenario has behaviour regions of `kind`.
    pub fn has_behaviour(&self, kind: BehaviourKind) -> bool {
        self.world
            .scenario()
            .behaviour_regions()
            .iter()
            .any(|b| b.kind == kind)
    }

    /// Whether `p` lies in a behaviour region of `kind`.
    pub fn is_in(&self, p: P2, kind: BehaviourKind) -> bool {
        self.world.scenario().behaviour_at(p.0, p.1, kind)
    }

    /// Whether the segment a–b enters a forbidden region (sampled every
    /// 0.1 m, ends included).
    pub fn crosses_forbidden(&self, a: P2, b: P2) -> bool {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / SAMPLE_STEP).ceil().clamp(1.0, 10_000.0) as usize;
        (0..=n).any(|i| {
            let t = i as f64 / n as f64;
            self.is_in(
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)),
                BehaviourKind::Forbidden,
            )
        })
    }
}
