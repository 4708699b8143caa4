//! The dynamic window approach (Fox, Burgard & Thrun, 1997) with CoNVOI's
//! reference-path cost.
//!
//! Each planning step: the [`window`] of velocities reachable within one
//! control period; `linear_samples × angular_samples` unicycle [`rollout`]s over
//! the horizon; the admissible set V_r (collision-free on the inflated grid and
//! able to brake before the nearest obstacle); the [`cost`] terms head, obs and
//! vel normalised over V_r, weighted, and the sum normalised over V_r again —
//! the paper's σ — for Q1 ∈ [0, 1] (eq. 1); plus α4·ref, the lateral distance in
//! metres to the nearest reference point ahead, when |θ_goal| ≤ θ_fov (Q2, eqs. 6–7).
//!
//! Why σ wraps the sum and ref stays in metres: with every term min–max
//! normalised side by side, head (a V around ω = 0, weight α1 = 10) beats ref
//! (weight α4 = 7.5) for every reference, and the robot would never leave the
//! straight line to the goal. Read as written, eq. 1 squashes Q1 into [0, 1] and
//! eq. 7 adds α4·ref on top, so the reference path steers while Q1 breaks ties
//! toward the goal, clearance and speed; V_r alone guarantees safety.

pub mod cost;
mod dwa;
mod params;
pub mod rollout;
pub mod window;

pub use dwa::{Command, PlanInput, PlanOutcome, PlanReport, Planner};
pub use params::{NoAdmissiblePolicy, PlannerParams, VelocityLimits, Weights};
pub use window::DynamicWindow;
