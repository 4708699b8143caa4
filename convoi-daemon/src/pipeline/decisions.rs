//! The decision stream: every context change, query, answer, failure and
//! extrapolation of the reference task, for people to watch and for recording.

use convoi_core::marking::MarkerTable;
use convoi_core::policy::QueryReason;

/// The topic of the decision stream in recordings (and the live view).
pub const DECISIONS_TOPIC: &str = "/convoi/decisions";

/// The JSON Schema of a [`DecisionRecord`].
pub const DECISION_SCHEMA: &str = include_str!("decision.schema.json");

/// Records one decision on [`DECISIONS_TOPIC`] at its own time.
pub fn record_decision(recorder: &convoi_bag::RecorderHandle, record: &DecisionRecord) {
    if let Ok(json) = serde_json::to_string(record) {
        recorder.json(
            DECISIONS_TOPIC,
            "convoi.Decision",
            DECISION_SCHEMA,
            record.log_time_ns(),
            json,
        );
    }
}

/// Where an answer came from and what it cost: the provider, its text as
/// received, the tokens, and the providers that failed before it.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct AnswerSource {
    /// The provider's label, or the stand-in that answered (`annotator
    /// (stand-in)`, `recorded`).
    pub provider: String,
    /// The model's text as received (none from a stand-in).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// Input tokens, when the server reported them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prompt_tokens: Option<u64>,
    /// Output tokens.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub completion_tokens: Option<u64>,
    /// All tokens.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_tokens: Option<u64>,
    /// HTTP requests sent to the provider that answered (1 + retries; 0 for a stand-in).
    #[serde(default)]
    pub attempts: u32,
    /// The providers tried before it and why each failed (failover).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failovers: Vec<String>,
    /// Numbers the model named that are not on the image (dropped).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropped: Vec<i64>,
    /// Markers it named more than once.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub repeated: Vec<u32>,
}

impl AnswerSource {
    /// An answer from a stand-in named `provider`.
    pub fn stand_in(provider: &str) -> Self {
        Self {
            provider: provider.to_string(),
            ..Self::default()
        }
    }

    /// What a provider's answer says about itself.
    pub fn from_vlm(a: &convoi_vlm::VlmAnswer) -> Self {
        Self {
            provider: a.provider.clone(),
            raw: Some(a.raw.clone()),
            prompt_tokens: a.usage.and_then(|u| u.prompt_tokens),
            completion_tokens: a.usage.and_then(|u| u.completion_tokens),
            total_tokens: a.usage.and_then(|u| u.total_tokens),
            attempts: a.attempts,
            failovers: a.failovers.iter().map(|f| f.to_string()).collect(),
            dropped: a.dropped.clone(),
            repeated: a.repeated.clone(),
        }
    }
}

/// A usable answer: the marker numbers and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// M_ref, in order.
    pub numbers: Vec<u32>,
    /// Who answered.
    pub source: AnswerSource,
}

impl Reply {
    /// `numbers` from a stand-in named `provider`.
    pub fn stand_in(numbers: Vec<u32>, provider: &str) -> Self {
        Self {
            numbers,
            source: AnswerSource::stand_in(provider),
        }
    }
}

/// `seconds` rounded to the microsecond: the times of a simulated run are
/// sums of f64 steps, and `4.99999999999999` says no more than `5.0`.
pub fn round_to_microsecond(seconds: f64) -> f64 {
    if seconds.is_finite() {
        (seconds * 1e6).round() / 1e6
    } else {
        seconds
    }
}

fn to_the_microsecond<S: serde::Serializer>(seconds: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(round_to_microsecond(*seconds))
}

/// One entry of the decision stream (also what gets recorded). As JSON, each
/// record is an object with `"kind"` (`context`, `query`, `answer`, …) and its
/// fields; times (`t`, `latency`) are written to the microsecond.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DecisionRecord {
    /// The detected context changed (or was detected for the first time).
    Context {
        /// Time of the image it was detected on.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// c_max ([`UNKNOWN_CONTEXT`] when detection is unavailable).
        name: String,
        /// Every context with its probability (empty when unknown).
        probabilities: Vec<(String, f64)>,
    },
    /// A query was sent.
    Query {
        /// Time sent.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Query id.
        id: u64,
        /// Why.
        reason: QueryReason,
        /// Context.
        context: String,
        /// Markers on the image.
        markers: usize,
        /// The prompt text sent with the image.
        prompt: String,
        /// Number → robot-frame point and pixel, and the candidates that got
        /// no number with why: how the answer becomes a path.
        table: MarkerTable,
    },
    /// An answer became the reference path.
    Answer {
        /// Time received.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Query id.
        id: u64,
        /// The marker numbers.
        numbers: Vec<u32>,
        /// The path, odom frame, as the markers gave it.
        path: Vec<(f64, f64)>,
        /// Where the followed path ends instead, when its last point lay past
        /// the goal (`ReferencePath::stop_short_of_goal`).
        #[serde(skip_serializing_if = "Option::is_none")]
        ends_short_of_goal_at: Option<(f64, f64)>,
        /// Seconds from send to answer.
        #[serde(serialize_with = "to_the_microsecond")]
        latency: f64,
        /// Who answered, its raw text and tokens.
        #[serde(flatten)]
        source: AnswerSource,
    },
    /// An answer failed the answer check (`reference.check_answers`): it
    /// was not driven.
    Rejected {
        /// Time received.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Query id.
        id: u64,
        /// The marker numbers answered.
        numbers: Vec<u32>,
        /// The markers that failed, each with why.
        failed: Vec<convoi_core::answer_check::FailedMarker>,
        /// Whether the image was asked about again without them (once per
        /// query; a re-ask that fails too is also a failure).
        asked_again: bool,
    },
    /// A query failed or its answer was unusable; the robot stays on Q1 or its old path.
    Failure {
        /// Time.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Query id (0 when no query could be made).
        id: u64,
        /// What went wrong.
        error: String,
    },
    /// The path was extended by extrapolation.
    Extrapolated {
        /// Time.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// The new point, odom frame.
        point: (f64, f64),
        /// `line`: along the fitted line; `goal`: the last stretch, bent toward the goal.
        toward: &'static str,
    },
    /// Extrapolation was refused.
    ExtrapolationRefused {
        /// Time.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Why (blocked, unpaved, off the image).
        why: &'static str,
    },
    /// The daemon's mode: `convoi`, or plain `dwa` with why (a fallback).
    Mode {
        /// Time.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// `convoi` or `dwa`.
        mode: String,
        /// Why (what is missing, what context detection is).
        notes: Vec<String>,
    },
    /// The control thread missed periods since the last record (an overrun).
    Overrun {
        /// Time.
        #[serde(serialize_with = "to_the_microsecond")]
        t: f64,
        /// Periods missed since the previous record.
        missed: u64,
        /// Periods missed since the start.
        total_missed: u64,
        /// Largest period error so far, µs.
        worst_period_error_us: u64,
    },
}

impl DecisionRecord {
    /// Its time as a recording's log time, ns.
    pub fn log_time_ns(&self) -> u64 {
        convoi_core::time::Stamp::from_secs_f64(self.t()).0.max(0) as u64
    }

    /// Its time, seconds on the pipeline clock.
    pub fn t(&self) -> f64 {
        match self {
            DecisionRecord::Context { t, .. }
            | DecisionRecord::Query { t, .. }
            | DecisionRecord::Answer { t, .. }
            | DecisionRecord::Rejected { t, .. }
            | DecisionRecord::Failure { t, .. }
            | DecisionRecord::Extrapolated { t, .. }
            | DecisionRecord::ExtrapolationRefused { t, .. }
            | DecisionRecord::Mode { t, .. }
            | DecisionRecord::Overrun { t, .. } => *t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_written_to_the_microsecond() {
        // A simulated clock is a sum of f64 steps: 0.05 added 100 times.
        let t = (0..100).fold(0.0, |t, _| t + 0.05);
        assert_ne!(t, 5.0);
        let records = [
            DecisionRecord::Failure {
                t,
                id: 3,
                error: "HTTP 503".into(),
            },
            DecisionRecord::Answer {
                t: 2.000000000000001,
                id: 1,
                numbers: vec![2],
                path: vec![(1.23456789012345, 0.5)],
                ends_short_of_goal_at: None,
                latency: 4.99999999999999,
                source: AnswerSource::stand_in("annotator (stand-in)"),
            },
            DecisionRecord::Extrapolated {
                t: 7.1234564999,
                point: (1.0, 2.0),
                toward: "line",
            },
        ];
        let lines: Vec<String> = records
            .iter()
            .map(|r| serde_json::to_string(r).expect("a record serialises"))
            .collect();
        assert!(lines[0].contains(r#""t":5.0,"#), "{}", lines[0]);
        assert!(lines[1].contains(r#""t":2.0,"#), "{}", lines[1]);
        assert!(lines[1].contains(r#""latency":5.0,"#), "{}", lines[1]);
        assert!(lines[2].contains(r#""t":7.123456,"#), "{}", lines[2]);
        // Positions keep their digits; only times are rounded.
        assert!(lines[1].contains("1.23456789012345"), "{}", lines[1]);
        // The records still follow the schema: its required keys, its keys
        // only, and a number for each time.
        let schema: serde_json::Value =
            serde_json::from_str(DECISION_SCHEMA).expect("the schema is JSON");
        let properties = schema["properties"].as_object().expect("properties");
        for line in &lines {
            let v: serde_json::Value = serde_json::from_str(line).expect("JSON");
            let object = v.as_object().expect("an object");
            for key in schema["required"].as_array().expect("required") {
                assert!(object.contains_key(key.as_str().unwrap_or("")), "{line}");
            }
            for (key, value) in object {
                let declared = properties
                    .get(key)
                    .unwrap_or_else(|| panic!("{key} is not in the schema"));
                if declared["type"] == "number" {
                    assert!(value.is_f64(), "{key} in {line}");
                }
            }
        }
        assert_eq!(round_to_microsecond(f64::INFINITY), f64::INFINITY);
        assert_eq!(
            round_to_microsecond(1_765_000_000.1234567),
            1_765_000_000.123457
        );
    }
}
