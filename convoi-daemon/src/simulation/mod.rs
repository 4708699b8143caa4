//! Closed-loop runs in the simulator: the simulator side of the robot-I/O
//! seam, stepped in lockstep with sim time so a run is deterministic.
//!
//! The ground-truth annotator (`convoi_sim::Annotator`) stands in for the
//! large VLM and the scenario's ground truth for CLIP, unless a real provider
//! or model is configured — every report says which.

mod embedded;
pub mod faults;
mod generic_annotator;
mod method;
mod oracle;
mod plan_inputs;
mod record;
mod run;
pub mod scenarios;
pub mod serve;
mod serve_map;
mod serve_report;
mod summary;

pub use embedded::{catalogue, platform_for};
pub use method::Method;
pub use oracle::Oracle;
pub use plan_inputs::PlanInputLog;
pub use record::SimRecorder;
pub use run::{QueryLog, RunOptions, RunResult, run};
pub use summary::{RunMetrics, quantile, summarize, timed_trajectory};

/// The faults of a run: the scenario's own `faults`, then `extra` (`--fault`).
pub fn fault_plan(
    scenario: &convoi_sim::Scenario,
    extra: &[convoi_sim::faults::Fault],
) -> convoi_sim::faults::FaultPlan {
    convoi_sim::faults::FaultPlan::new(scenario.faults().iter().chain(extra).copied().collect())
}
