//! The tables of `convoi eval` (eval.md): per scenario and method, over the
//! seeds — the behaviour table, then Table I (reference paths) and Table II
//! (navigation) shaped like the paper's.

use super::table::{Table, or_dash};
use crate::simulation::{Method, RunMetrics};

/// The runs of one scenario and method: one row of the tables.
struct Group<'a> {
    scenario: &'a str,
    method: Method,
    runs: Vec<&'a RunMetrics>,
}

impl<'a> Group<'a> {
    /// The runs of every scenario × method, scenario-major, in the order given.
    fn all(
        rows: &'a [RunMetrics],
        scenarios: &'a [String],
        methods: &'a [Method],
    ) -> Vec<Group<'a>> {
        scenarios
            .iter()
            .flat_map(|sc| {
                methods.iter().map(move |&method| Group {
                    scenario: sc,
                    method,
                    runs: rows
                        .iter()
                        .filter(|r| r.scenario == *sc && r.method == method)
                        .collect(),
                })
            })
            .collect()
    }

    fn runs(&self) -> impl Iterator<Item = &'a RunMetrics> + '_ {
        self.runs.iter().copied()
    }

    fn count(&self, pred: impl Fn(&RunMetrics) -> bool) -> usize {
        self.runs().filter(|r| pred(r)).count()
    }

    fn sum(&self, figure: impl Fn(&RunMetrics) -> usize) -> usize {
        self.runs().map(figure).sum()
    }
}

/// The mean of the finite values, `None` for none.
fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Mean and sample standard deviation of the finite values, as `m ± s`
/// (`m` alone for one value, `–` for none), `d` decimals.
fn mean_std(v: impl Iterator<Item = f64>, d: usize) -> String {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    let Some(m) = mean(v.iter().copied()) else {
        return "–".into();
    };
    if v.len() < 2 {
        return format!("{m:.d$}");
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64;
    format!("{m:.d$} ± {:.d$}", var.sqrt())
}

/// The rules broken and in how many of the seeds, in the order first seen.
fn rules_broken(g: &Group) -> String {
    let mut broken: Vec<(&str, usize)> = Vec::new();
    for rule in g.runs().flat_map(|r| r.broken_rules.iter().copied()) {
        match broken.iter_mut().find(|(b, _)| *b == rule) {
            Some((_, k)) => *k += 1,
            None => broken.push((rule, 1)),
        }
    }
    if broken.is_empty() {
        return "–".to_string();
    }
    let n = g.runs.len();
    broken
        .iter()
        .map(|(b, k)| format!("{b} {k}/{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The first two columns of every table: scenario and method.
fn keyed<'g>() -> Table<'static, Group<'g>> {
    Table::new()
        .column("scenario", |g: &Group| g.scenario.to_string())
        .column("method", |g: &Group| g.method.to_string())
}

/// The headline table: behaviour metrics mean ± std over seeds, and how
/// many seeds behaved (the rule is in docs/eval.md).
fn behaviour_table(groups: &[Group], evidence: &str) -> String {
    let table = keyed()
        .column("behaved", |g| {
            format!("{}/{}", g.count(|r| r.behaved), g.runs.len())
        })
        .column("preferred share ↑", |g| {
            mean_std(g.runs().filter_map(|r| r.behaviour.preferred_share), 2)
        })
        .column("forbidden (m) ↓", |g| {
            mean_std(g.runs().map(|r| r.behaviour.forbidden_distance), 2)
        })
        .column("forbidden (s) ↓", |g| {
            mean_std(g.runs().map(|r| r.behaviour.forbidden_time), 1)
        })
        .column("plain road (m) ↓", |g| {
            mean_std(g.runs().filter_map(|r| r.behaviour.plain_road_distance), 2)
        })
        .column("crossed on crosswalk", |g| {
            let crossed: Vec<bool> = g
                .runs()
                .filter_map(|r| r.behaviour.crossed_on_crosswalk)
                .collect();
            if crossed.is_empty() {
                "–".to_string()
            } else {
                let on = crossed.iter().filter(|c| **c).count();
                format!("{on}/{}", crossed.len())
            }
        })
        .column("group passes ↓", |g| {
            mean_std(g.runs().map(|r| r.behaviour.group_passes as f64), 1)
        })
        .column("closest person (m)", |g| {
            mean_std(g.runs().filter_map(|r| r.behaviour.closest_person), 2)
        })
        .column("rules broken (seeds)", rules_broken);
    format!(
        "### Behaviour — {evidence}\n\nThe rule of \"behaved\" is in docs/eval.md (\"Behaviour metrics and the behaved verdict\"); mean ± std over seeds.\n\n{}",
        table.markdown(groups)
    )
}

/// Table I: the reference paths of the methods that ask the VLM, means over seeds.
fn reference_path_table(groups: &[Group], evidence: &str) -> String {
    let table = keyed()
        .column("ref. path error (m) ↓", |g| {
            or_dash(mean(g.runs().filter_map(|r| r.reference_path_error)), 3)
        })
        .column("cosine sim. ↑", |g| {
            or_dash(mean(g.runs().filter_map(|r| r.cosine_similarity)), 3)
        })
        .column("% unacceptable ↓", |g| {
            let u = mean(g.runs().filter_map(|r| r.unacceptable_paths));
            or_dash(u.map(|u| 100.0 * u), 1)
        })
        .column("inference (s) ↓", |g| {
            or_dash(mean(g.runs().filter_map(|r| r.inference_time)), 3)
        })
        .column("queries/m", |g| {
            or_dash(mean(g.runs().map(|r| r.queries_per_metre)), 3)
        })
        .column("failed / queries", |g| {
            format!("{} / {}", g.sum(|r| r.failed_queries), g.sum(|r| r.queries))
        })
        .column("rejected by the check", |g| {
            g.sum(|r| r.rejected_answers).to_string()
        });
    format!(
        "### Table I — reference paths (against the ground-truth annotator's pick) — {evidence}\n\n{}",
        table.markdown(groups.iter().filter(|g| g.method.uses_vlm()))
    )
}

/// Table II: navigation against the reference route, means over seeds.
fn navigation_table(groups: &[Group], evidence: &str) -> String {
    let table = keyed()
        .column("Fréchet (m) ↓", |g| {
            or_dash(mean(g.runs().map(|r| r.frechet)), 3)
        })
        .column("norm. length ≈ 1", |g| {
            or_dash(mean(g.runs().map(|r| r.normalized_length)), 3)
        })
        .column("mean v (m/s) ↑", |g| {
            or_dash(mean(g.runs().map(|r| r.mean_velocity)), 3)
        })
        .column("turns ↓", |g| or_dash(mean(g.runs().map(|r| r.turns)), 2))
        .column("collisions", |g| g.sum(|r| r.collisions).to_string())
        .column("goal reached", |g| {
            format!("{}/{}", g.count(|r| r.reached_goal), g.runs.len())
        })
        .column("step median / p99 (µs)", |g| {
            format!(
                "{} / {}",
                or_dash(mean(g.runs().map(|r| r.step_median_us)), 0),
                or_dash(mean(g.runs().map(|r| r.step_p99_us)), 0)
            )
        });
    format!(
        "### Table II — navigation (against the reference route) — {evidence}\n\n{}",
        table.markdown(groups)
    )
}

/// The behaviour table, then Tables I and II averaged over seeds, rows per
/// scenario (in `scenarios`' order) and method (in `methods`' order); every
/// heading says what the tables show (`evidence`, `Oracle::evidence`).
pub fn eval_markdown(
    rows: &[RunMetrics],
    methods: &[Method],
    scenarios: &[String],
    evidence: &str,
) -> String {
    let groups = Group::all(rows, scenarios, methods);
    format!(
        "{}\n{}\n{}",
        behaviour_table(&groups, evidence),
        reference_path_table(&groups, evidence),
        navigation_table(&groups, evidence)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_leaves_out_what_is_not_finite() {
        assert_eq!(mean([1.0, f64::NAN, 3.0].into_iter()), Some(2.0));
        assert_eq!(mean([f64::INFINITY].into_iter()), None);
    }

    #[test]
    fn mean_std_shows_the_spread_only_for_two_or_more() {
        assert_eq!(mean_std(std::iter::empty(), 2), "–");
        assert_eq!(mean_std([1.234].into_iter(), 2), "1.23");
        assert_eq!(mean_std([1.0, 3.0].into_iter(), 1), "2.0 ± 1.4");
    }
}
