//! The decision stream: every context change, query, answer, failure and
//! extrapolation of the reference task, for people to watch and for recording.

use convoi_core::policy::QueryReason;

/// One entry of the decision stream (also what gets recorded). As JSON, each
/// record is an object with `"kind"` (`context`, `query`, `answer`, …) and its fields.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DecisionRecord {
    /// The detected context changed (or was detected for the first time).
    Context {
        /// Time of the image it was detected on.
        t: f64,
        /// c_max ([`UNKNOWN_CONTEXT`] when detection is unavailable).
        name: String,
        /// Every context with its probability (empty when unknown).
        probabilities: Vec<(String, f64)>,
    },
    /// A query was sent.
    Query {
        /// Time sent.
        t: f64,
        /// Query id.
        id: u64,
        /// Why.
        reason: QueryReason,
        /// Context.
        context: String,
        /// Markers on the image.
        markers: usize,
    },
    /// An answer became the reference path.
    Answer {
        /// Time received.
        t: f64,
        /// Query id.
        id: u64,
        /// The marker numbers.
        numbers: Vec<u32>,
        /// The path, odom frame.
        path: Vec<(f64, f64)>,
        /// Seconds from send to answer.
        latency: f64,
    },
    /// A query failed or its answer was unusable; the robot stays on Q1 or its old path.
    Failure {
        /// Time.
        t: f64,
        /// Query id (0 when no query could be made).
        id: u64,
        /// What went wrong.
        error: String,
    },
    /// The path was extended by extrapolation.
    Extrapolated {
        /// Time.
        t: f64,
        /// The new point, odom frame.
        point: (f64, f64),
    },
    /// Extrapolation was refused.
    ExtrapolationRefused {
        /// Time.
        t: f64,
        /// Why (blocked, unpaved, off the image).
        why: &'static str,
    },
}
