//! The tables of single runs (one row per [`RunMetrics`]): the metrics and
//! the behaviour in Markdown (`convoi demo`'s metrics.md, `convoi eval`'s
//! runs.md), every figure as CSV (eval.csv), and a driven path as CSV.

use super::table::{Table, or_dash, yes_no};
use crate::simulation::RunMetrics;

/// `x` with `decimals` decimals, or an empty field for none (a CSV field).
fn or_empty(x: Option<f64>, decimals: usize) -> String {
    x.map_or(String::new(), |x| format!("{x:.decimals$}"))
}

/// The metrics as a Markdown table (one row per run).
pub fn metrics_markdown(rows: &[RunMetrics]) -> String {
    Table::<RunMetrics>::new()
        .column("scenario", |m| m.scenario.clone())
        .column("method", |m| m.method.to_string())
        .column("Fréchet (m)", |m| format!("{:.3}", m.frechet))
        .column("norm. length", |m| format!("{:.3}", m.normalized_length))
        .column("mean v (m/s)", |m| format!("{:.3}", m.mean_velocity))
        .column("turns", |m| format!("{:.2}", m.turns))
        .column("ref. path error (m)", |m| {
            or_dash(m.reference_path_error, 3)
        })
        .column("cosine sim.", |m| or_dash(m.cosine_similarity, 3))
        .column("% unacceptable", |m| {
            or_dash(m.unacceptable_paths.map(|u| 100.0 * u), 0)
        })
        .column("inference (s)", |m| or_dash(m.inference_time, 3))
        .column("queries", |m| m.queries.to_string())
        .column("failed", |m| m.failed_queries.to_string())
        .column("rejected", |m| m.rejected_answers.to_string())
        .column("queries/m", |m| format!("{:.3}", m.queries_per_metre))
        .column("collisions", |m| m.collisions.to_string())
        .column("goal", |m| yes_no(m.reached_goal).to_string())
        .column("step median / p99 (µs)", |m| {
            format!("{:.0} / {:.0}", m.step_median_us, m.step_p99_us)
        })
        .markdown(rows)
}

/// The behaviour metrics and the behaved verdict as a Markdown table with
/// its heading (one row per run); `evidence` says what it shows
/// (`Oracle::evidence`).
pub fn behaviour_markdown(rows: &[RunMetrics], evidence: &str) -> String {
    let table = Table::<RunMetrics>::new()
        .column("scenario", |m| m.scenario.clone())
        .column("method", |m| m.method.to_string())
        .column("seed", |m| m.seed.to_string())
        .column("behaved", |m| yes_no(m.behaved).to_string())
        .column("preferred share", |m| {
            or_dash(m.behaviour.preferred_share, 2)
        })
        .column("forbidden (m)", |m| {
            format!("{:.2}", m.behaviour.forbidden_distance)
        })
        .column("forbidden (s)", |m| {
            format!("{:.1}", m.behaviour.forbidden_time)
        })
        .column("plain road (m)", |m| {
            or_dash(m.behaviour.plain_road_distance, 2)
        })
        .column("crossed on crosswalk", |m| {
            m.behaviour
                .crossed_on_crosswalk
                .map_or("–", yes_no)
                .to_string()
        })
        .column("group passes", |m| m.behaviour.group_passes.to_string())
        .column("closest person (m)", |m| {
            or_dash(m.behaviour.closest_person, 2)
        })
        .column("why not", |m| {
            if m.behaviour_failures.is_empty() {
                "–".to_string()
            } else {
                m.behaviour_failures.join("; ")
            }
        });
    format!("### Behaviour — {evidence}\n\n{}", table.markdown(rows))
}

/// Every figure of every run as CSV (one line per run; fields named as in
/// the JSON).
pub fn metrics_csv(rows: &[RunMetrics]) -> String {
    Table::<RunMetrics>::new()
        .column("scenario", |r| r.scenario.clone())
        .column("method", |r| format!("{:?}", r.method))
        .column("seed", |r| r.seed.to_string())
        .column("frechet", |r| format!("{:.5}", r.frechet))
        .column("normalized_length", |r| {
            format!("{:.5}", r.normalized_length)
        })
        .column("mean_velocity", |r| format!("{:.5}", r.mean_velocity))
        .column("turns", |r| format!("{:.3}", r.turns))
        .column("reference_path_error", |r| {
            or_empty(r.reference_path_error, 5)
        })
        .column("cosine_similarity", |r| or_empty(r.cosine_similarity, 5))
        .column("unacceptable_paths", |r| or_empty(r.unacceptable_paths, 5))
        .column("inference_time", |r| or_empty(r.inference_time, 5))
        .column("collisions", |r| r.collisions.to_string())
        .column("reached_goal", |r| r.reached_goal.to_string())
        .column("queries", |r| r.queries.to_string())
        .column("answered_queries", |r| r.answered_queries.to_string())
        .column("failed_queries", |r| r.failed_queries.to_string())
        .column("rejected_answers", |r| r.rejected_answers.to_string())
        .column("queries_per_metre", |r| {
            format!("{:.5}", r.queries_per_metre)
        })
        .column("q2_share", |r| format!("{:.4}", r.q2_share))
        .column("step_median_us", |r| format!("{:.1}", r.step_median_us))
        .column("step_p99_us", |r| format!("{:.1}", r.step_p99_us))
        .column("duration", |r| format!("{:.2}", r.duration))
        .column("preferred_share", |r| {
            or_empty(r.behaviour.preferred_share, 5)
        })
        .column("forbidden_distance", |r| {
            format!("{:.4}", r.behaviour.forbidden_distance)
        })
        .column("forbidden_time", |r| {
            format!("{:.2}", r.behaviour.forbidden_time)
        })
        .column("plain_road_distance", |r| {
            or_empty(r.behaviour.plain_road_distance, 5)
        })
        .column("crossed_on_crosswalk", |r| {
            r.behaviour
                .crossed_on_crosswalk
                .map_or(String::new(), |c| c.to_string())
        })
        .column("group_passes", |r| r.behaviour.group_passes.to_string())
        .column("closest_person", |r| {
            or_empty(r.behaviour.closest_person, 5)
        })
        .column("behaved", |r| r.behaved.to_string())
        .column("broken_rules", |r| r.broken_rules.join(";"))
        .csv(rows)
}

/// A path as CSV: `x,y` in metres, 4 decimals, one line per point.
pub fn path_csv(points: &[(f64, f64)]) -> String {
    Table::<(f64, f64)>::new()
        .column("x", |p| format!("{:.4}", p.0))
        .column("y", |p| format!("{:.4}", p.1))
        .csv(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_is_x_and_y_with_four_decimals() {
        assert_eq!(
            path_csv(&[(0.0, 1.5), (-2.25, 3.123456)]),
            "x,y\n0.0000,1.5000\n-2.2500,3.1235\n"
        );
    }
}
