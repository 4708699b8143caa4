//! The paper's metrics of one run (Tables I and II), plus collisions, goal
//! reached, VLM queries per metre, control-step timing, and the behaviour
//! metrics with the behaved verdict (`convoi_sim::behaviour`).

use super::{Method, RunResult};
use crate::pipeline::decisions::DecisionRecord;
use convoi_core::metrics::{
    cosine_similarity, discrete_frechet, normalized_length, path_length, reference_path_error,
    resample, turns,
};

/// Spacing both curves are resampled at before the discrete Fréchet distance, metres.
pub const FRECHET_SPACING: f64 = 0.05;
use convoi_sim::Scenario;
use serde::Serialize;

/// One row of the evaluation tables.
#[derive(Debug, Clone, Serialize)]
pub struct RunMetrics {
    /// Scenario name.
    pub scenario: String,
    /// Method.
    pub method: Method,
    /// Seed.
    pub seed: u64,
    /// Table II: Fréchet distance to the reference route, metres (discrete, both
    /// curves resampled every 5 cm so it approximates the continuous distance).
    pub frechet: f64,
    /// Table II: trajectory length / straight-line distance to the goal.
    pub normalized_length: f64,
    /// Table II: mean forward velocity, m/s.
    pub mean_velocity: f64,
    /// Full turns of the trajectory (`convoi_core::metrics::turns`, 5 cm
    /// steps): loops and circling at the goal show here.
    pub turns: f64,
    /// Table I: mean reference path error against the ground-truth pick, metres (None without queries).
    pub reference_path_error: Option<f64>,
    /// Table I: mean cosine similarity with the ground-truth pick.
    pub cosine_similarity: Option<f64>,
    /// Table I: share of answered reference paths with a point on unacceptable terrain.
    pub unacceptable_paths: Option<f64>,
    /// Table I: mean time from query to answer, seconds.
    pub inference_time: Option<f64>,
    /// Collisions counted by the world.
    pub collisions: usize,
    /// Whether the goal was reached.
    pub reached_goal: bool,
    /// Queries sent.
    pub queries: usize,
    /// Of them, those whose answer became a reference path.
    pub answered_queries: usize,
    /// Of them, those that failed: an error from the VLM, an answer naming no
    /// usable marker, or none by the deadline (each has a `failure` decision).
    /// The rest (`queries − answered − failed`) were still waiting for their
    /// answer when the run ended.
    pub failed_queries: usize,
    /// Answers the answer check rejected (`reference.check_answers`; each
    /// has a `rejected` decision): not driven. One that was asked again is
    /// neither answered nor failed; one that was not is failed too.
    pub rejected_answers: usize,
    /// Queries per metre driven.
    pub queries_per_metre: f64,
    /// Control steps that used Q2, as a share of all steps.
    pub q2_share: f64,
    /// Median control-step wall time, microseconds.
    pub step_median_us: f64,
    /// 99th percentile control-step wall time, microseconds.
    pub step_p99_us: f64,
    /// Sim seconds driven.
    pub duration: f64,
    /// Behaviour metrics of the trajectory against the scenario's rules
    /// (`convoi_sim::behaviour`; in the JSON as top-level keys).
    #[serde(flatten)]
    pub behaviour: convoi_sim::Behaviour,
    /// The behaved verdict (docs/eval.md, "Behaviour metrics and the behaved verdict").
    pub behaved: bool,
    /// The rules broken, by name (`goal`, `collision`, `forbidden`, `group
    /// pass`, `preferred share`, `crosswalk`; empty when behaved).
    pub broken_rules: Vec<&'static str>,
    /// The same in words, with the figures.
    pub behaviour_failures: Vec<String>,
}

/// The `q` quantile (0–1) of `values` (nearest rank).
pub fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// How many of `run`'s queries failed: distinct query ids with a failure
/// record (id 0 is a query that could not be made, not a failed one).
fn failed_queries(run: &RunResult) -> usize {
    let failed: std::collections::BTreeSet<u64> = run
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Failure { id, .. } if *id != 0 => Some(*id),
            _ => None,
        })
        .collect();
    run.queries
        .iter()
        .filter(|q| failed.contains(&q.id))
        .count()
}

/// Computes the metrics of `run`. The ground truth of each query is what the
/// ground-truth annotator picked on the same marked image when it was sent.
pub fn summarize(run: &RunResult, scenario: &Scenario, seed: u64) -> RunMetrics {
    let route = scenario.reference_route();
    let driven = path_length(&run.trajectory);
    let answered: Vec<_> = run.queries.iter().filter(|q| q.numbers.is_some()).collect();
    let mut errors = Vec::new();
    let mut cosines = Vec::new();
    let mut unacceptable = 0usize;
    for q in &answered {
        let (Ok(gt), Ok(got)) = (
            q.table.path(&q.truth),
            q.table.path(q.numbers.as_deref().unwrap_or(&[])),
        ) else {
            continue;
        };
        if let Some(e) = reference_path_error(&gt, &got) {
            errors.push(e);
        }
        if let Some(c) = cosine_similarity((0.0, 0.0), &gt, &got) {
            cosines.push(c);
        }
        if q.path_world
            .iter()
            .any(|&(x, y)| !scenario.is_acceptable(x, y))
        {
            unacceptable += 1;
        }
    }
    let behaviour = convoi_sim::behaviour(
        scenario,
        &timed_trajectory(run),
        run.closest_person.metres(),
    );
    let verdict = convoi_sim::verdict(
        scenario.family(),
        &behaviour,
        run.reached_goal,
        run.collisions,
    );
    RunMetrics {
        scenario: run.scenario.clone(),
        method: run.method,
        seed,
        frechet: discrete_frechet(
            &resample(route, FRECHET_SPACING),
            &resample(&run.trajectory, FRECHET_SPACING),
        )
        .unwrap_or(f64::NAN),
        normalized_length: normalized_length(&run.trajectory, scenario.goal()).unwrap_or(f64::NAN),
        mean_velocity: mean(run.speeds.iter().copied()).unwrap_or(0.0),
        turns: turns(&run.trajectory, 0.05),
        reference_path_error: mean(errors.into_iter()),
        cosine_similarity: mean(cosines.into_iter()),
        unacceptable_paths: (!answered.is_empty())
            .then(|| unacceptable as f64 / answered.len() as f64),
        inference_time: mean(answered.iter().filter_map(|q| q.latency)),
        collisions: run.collisions,
        reached_goal: run.reached_goal,
        queries: run.queries.len(),
        answered_queries: answered.len(),
        failed_queries: failed_queries(run),
        rejected_answers: run
            .records
            .iter()
            .filter(|r| matches!(r, DecisionRecord::Rejected { .. }))
            .count(),
        queries_per_metre: if driven > 1e-9 {
            run.queries.len() as f64 / driven
        } else {
            0.0
        },
        q2_share: if run.step_times_us.is_empty() {
            0.0
        } else {
            run.q2_steps as f64 / run.step_times_us.len() as f64
        },
        step_median_us: quantile(&run.step_times_us, 0.5),
        step_p99_us: quantile(&run.step_times_us, 0.99),
        duration: run.duration,
        behaved: verdict.behaved,
        broken_rules: verdict.broken,
        behaviour_failures: verdict.failures,
        behaviour,
    }
}

/// The run's trajectory with the sim time of each point: point k was
/// recorded at the start of control step k (the last one, after the last
/// step, at the end of the run).
pub fn timed_trajectory(run: &RunResult) -> Vec<convoi_sim::TimedPoint> {
    run.trajectory
        .iter()
        .enumerate()
        .map(|(k, &position)| convoi_sim::TimedPoint {
            t: run.steps.get(k).map_or(run.duration, |s| s.0),
            position,
        })
        .collect()
}
