//! The dynamic window approach (Fox, Burgard & Thrun, 1997) with CoNVOI's
//! reference-path cost.
//!
//! Each planning step: the [`window`] of velocities reachable within one
//! control period; `linear_samples × angular_samples` unicycle [`rollout`]s over
//! the horizon; the admissible set V_r (collision-free on the inflated grid and
//! able to brake before the nearest obstacle); the [`cost`] terms head, obs and
//! vel normalised over V_r (each sample's share of the term's total), weighted,
//! and the sum min–max normalised over V_r — the paper's σ — for Q1 ∈ [0, 1]
//! (eq. 1); plus α4·ref, the distance in metres across the reference path at
//! the point followed (eq. 6, with a dead band), when |θ_goal| ≤ θ_fov and the
//! goal lies beyond that point (Q2, eq. 7). Under Q2, head measures the
//! bearing of a pursuit point on the path's line beyond the rollouts' reach
//! (`cost::carrot`). `docs/planner.md` explains each choice.

mod clearance_scan;
pub mod cost;
mod dwa;
mod params;
pub mod plan_record;
#[doc(hidden)]
pub mod reference_dwa;
pub mod rollout;
pub mod window;

pub use dwa::{Command, PlanInput, PlanOutcome, PlanReport, Planner};
pub use params::{NoAdmissiblePolicy, PlannerParams, VelocityLimits, Weights};
pub use window::DynamicWindow;
