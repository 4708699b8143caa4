//! How a replay's queries and answers differ from the recorded ones: the
//! n-th query of each is compared (sent at another time, for another
//! reason, with other markers), and the n-th answer (other numbers).

use serde_json::Value;

/// Queries sent more than this apart count as sent at another time, seconds.
pub const TIME_TOLERANCE: f64 = 0.25;

/// The differences of the decision streams.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct QueryDifferences {
    /// Queries in the recording.
    pub recorded_queries: usize,
    /// Queries the replay made.
    pub replayed_queries: usize,
    /// Of the queries compared pairwise, those sent more than
    /// [`TIME_TOLERANCE`] apart.
    pub other_time: usize,
    /// … sent for another reason.
    pub other_reason: usize,
    /// … with another number of markers.
    pub other_markers: usize,
    /// Answers in the recording.
    pub recorded_answers: usize,
    /// Answers in the replay.
    pub replayed_answers: usize,
    /// Of the answers compared pairwise, those naming other markers.
    pub other_numbers: usize,
    /// The first answer that differs: "answer N: recorded [...], replayed [...]".
    pub first_difference: Option<String>,
}

fn of_kind<'a>(records: &'a [Value], kind: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
    records.iter().filter(move |r| r["kind"] == kind)
}

/// Compares `replayed` with `recorded` (decision records as JSON).
pub fn compare(recorded: &[Value], replayed: &[Value]) -> QueryDifferences {
    let mut d = QueryDifferences::default();
    let (rq, pq): (Vec<_>, Vec<_>) = (
        of_kind(recorded, "query").collect(),
        of_kind(replayed, "query").collect(),
    );
    d.recorded_queries = rq.len();
    d.replayed_queries = pq.len();
    for (a, b) in rq.iter().zip(&pq) {
        let dt = (a["t"].as_f64().unwrap_or(f64::NAN) - b["t"].as_f64().unwrap_or(f64::NAN)).abs();
        // A time missing from either (NaN) counts as another time.
        if dt.is_nan() || dt > TIME_TOLERANCE {
            d.other_time += 1;
        }
        if a["reason"] != b["reason"] {
            d.other_reason += 1;
        }
        if a["markers"] != b["markers"] {
            d.other_markers += 1;
        }
    }
    let (ra, pa): (Vec<_>, Vec<_>) = (
        of_kind(recorded, "answer").collect(),
        of_kind(replayed, "answer").collect(),
    );
    d.recorded_answers = ra.len();
    d.replayed_answers = pa.len();
    for (i, (a, b)) in ra.iter().zip(&pa).enumerate() {
        if a["numbers"] != b["numbers"] {
            d.other_numbers += 1;
            d.first_difference.get_or_insert_with(|| {
                format!(
                    "answer {}: recorded {}, replayed {}",
                    i + 1,
                    a["numbers"],
                    b["numbers"]
                )
            });
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn pairs_are_compared_in_order() {
        let recorded = vec![
            json!({"kind": "query", "t": 1.0, "reason": "no_path", "markers": 12}),
            json!({"kind": "answer", "t": 6.0, "numbers": [1, 4]}),
            json!({"kind": "query", "t": 9.0, "reason": "path_end", "markers": 10}),
            json!({"kind": "answer", "t": 14.0, "numbers": [2, 5]}),
        ];
        let replayed = vec![
            json!({"kind": "query", "t": 1.1, "reason": "no_path", "markers": 12}),
            json!({"kind": "answer", "t": 6.1, "numbers": [1, 4]}),
            json!({"kind": "query", "t": 9.5, "reason": "context_changed", "markers": 11}),
            json!({"kind": "answer", "t": 14.5, "numbers": [3, 5]}),
            json!({"kind": "query", "t": 20.0, "reason": "path_end", "markers": 9}),
        ];
        let d = compare(&recorded, &replayed);
        assert_eq!((d.recorded_queries, d.replayed_queries), (2, 3));
        assert_eq!((d.other_time, d.other_reason, d.other_markers), (1, 1, 1));
        assert_eq!(
            (d.recorded_answers, d.replayed_answers, d.other_numbers),
            (2, 2, 1)
        );
        assert_eq!(
            d.first_difference.as_deref(),
            Some("answer 2: recorded [2,5], replayed [3,5]")
        );
        assert_eq!(compare(&recorded, &recorded).other_numbers, 0);
    }
}
