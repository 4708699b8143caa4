//! `convoi eval`: every scenario × method × seed in the simulator, tables
//! shaped like the paper's Table I and Table II, as CSV, JSON and Markdown.

use super::config_file;
use crate::commands::demo::{behaviour_markdown, find_scenario, metrics_markdown};
use anyhow::{Context, Result, anyhow};
use convoi_daemon::simulation::{self, Method, Oracle, RunMetrics, RunOptions, summarize};
use convoi_sim::{Annotator, ErrorModel, ErrorProfile};
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Scenario names or files (default: every built-in scenario).
    #[arg(long, num_args = 1..)]
    pub scenarios: Vec<String>,
    /// Methods (default: all five).
    #[arg(long, value_enum, num_args = 1..)]
    pub methods: Vec<convoi_daemon::simulation::Method>,
    /// Seeds per scenario and method (1 to 1000).
    #[arg(long, default_value_t = 1, value_parser = super::values::seeds)]
    pub seeds: u64,
    /// Simulated VLM latency, seconds (0 to 120).
    #[arg(long, default_value_t = 5.0, value_parser = super::values::latency_s, allow_negative_numbers = true)]
    pub latency: f64,
    /// Where to write eval.md, eval.json, eval.csv.
    #[arg(long, default_value = "convoi-eval")]
    pub out: PathBuf,
    /// The paper's fixed d_thresh only: no predictive querying, whatever
    /// the platform's `reference.predictive` says.
    #[arg(long)]
    pub no_predictive: bool,
    /// Ask the [vlm] providers of this platform file instead of the ground-truth
    /// annotator (runs in real time while a query is in flight).
    #[arg(long)]
    pub vlm: Option<PathBuf>,
    /// Wrap the ground-truth annotator's answers in the VLM error model, a
    /// stand-in for a VLM's mistakes calibrated to the paper's Table I:
    /// none (the annotator as it is), gpt4v, no-mmvm or no-cbp (docs/eval.md
    /// lists each profile's rates). The profile draws the latencies
    /// (`--latency` applies to `none` only).
    #[arg(long, value_name = "PROFILE", default_value = "none", value_parser = ErrorProfile::parse, conflicts_with = "vlm")]
    pub vlm_model: ErrorProfile,
    /// Do not record each run as MCAP (`runs/<scenario>-<method>-seed<N>.mcap`,
    /// the form `convoi run --record` writes; `convoi replay` plays them back).
    #[arg(long)]
    pub no_record: bool,
    /// Inject a fault into every run: KIND[=VALUE]@START[-END] in sim
    /// seconds (repeatable; docs/faults.md). Added to each scenario's own `faults`.
    #[arg(long = "fault", value_name = "KIND[=VALUE]@START[-END]")]
    pub faults: Vec<convoi_sim::faults::Fault>,
}

/// Starts recording one run into `runs/` of `out`.
fn run_recorder(out: &std::path::Path, name: &str) -> Result<convoi_bag::Recorder> {
    let dir = out.join("runs");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join(format!("{name}.mcap"));
    let writer = convoi_bag::BagWriter::create(&path, convoi_bag::BagOptions::default())
        .with_context(|| format!("cannot create {}", path.display()))?;
    Ok(convoi_bag::Recorder::start(writer, 1 << 16)?)
}

/// Runs the evaluation.
pub fn run(args: &EvalArgs) -> Result<ExitCode> {
    let names: Vec<String> = if args.scenarios.is_empty() {
        convoi_sim::builtin_scenarios()
            .into_iter()
            .map(|(n, _)| n)
            .collect()
    } else {
        args.scenarios.clone()
    };
    let scenarios = names
        .iter()
        .map(|n| find_scenario(n))
        .collect::<Result<Vec<_>>>()?;
    let methods: Vec<Method> = if args.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        args.methods.clone()
    };
    let catalogue = simulation::catalogue().map_err(|e| anyhow!(e))?;
    let total = (scenarios.len() * methods.len() * args.seeds as usize) as u64;
    let oracle = match &args.vlm {
        Some(path) => {
            let loaded = config_file::load(path)?;
            Oracle::Vlm(
                crate::commands::demo::live_vlm(&loaded.platform.vlm)
                    .with_context(|| format!("in {}", path.display()))?,
            )
        }
        None => match args.vlm_model {
            ErrorProfile::None => Oracle::Annotator(Annotator::new(args.latency)),
            profile => Oracle::ErrorModel {
                annotator: Annotator::new(args.latency),
                model: ErrorModel::new(profile),
            },
        },
    };
    println!(
        "convoi eval: {} scenarios × {} methods × {} seeds{}; VLM: {}; context: scenario ground truth (a stand-in for CLIP)",
        scenarios.len(),
        methods.len(),
        args.seeds,
        if args.no_predictive {
            ", no predictive queries"
        } else {
            ""
        },
        oracle.describe()
    );
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg:40} [{bar:40}] {pos}/{len} runs ({elapsed}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut rows: Vec<RunMetrics> = Vec::new();
    for scenario in &scenarios {
        let (_, mut platform) =
            simulation::platform_for(scenario.family()).map_err(|e| anyhow!(e))?;
        if args.no_predictive {
            platform.reference.predictive = false;
        }
        for &method in &methods {
            for seed in 1..=args.seeds {
                bar.set_message(format!("{} / {method} / seed {seed}", scenario.name()));
                // The method as --methods spells it (no spaces or slashes).
                let slug = clap::ValueEnum::to_possible_value(&method)
                    .map_or_else(|| format!("{method:?}"), |v| v.get_name().to_string());
                let name = format!("{}-{slug}-seed{seed}", scenario.name());
                let recorder = if args.no_record {
                    None
                } else {
                    Some(run_recorder(&args.out, &name)?)
                };
                let options = RunOptions {
                    seed,
                    record: recorder
                        .as_ref()
                        .and_then(|r| r.handle())
                        .map(simulation::SimRecorder::new),
                    faults: simulation::fault_plan(scenario, &args.faults),
                    ..RunOptions::new(oracle.clone())
                };
                let r = simulation::run(
                    scenario,
                    &platform,
                    &catalogue,
                    method,
                    &options,
                    &mut |_| {},
                )
                .map_err(|e| anyhow!("{}: {e}", scenario.name()))?;
                drop(options);
                if let Some(rec) = recorder {
                    let dropped = rec
                        .stats()
                        .dropped
                        .load(std::sync::atomic::Ordering::Relaxed);
                    rec.finish()
                        .with_context(|| format!("cannot finish the recording of {name}"))?;
                    if dropped > 0 {
                        tracing::warn!(
                            "{name}: {dropped} messages did not fit the recording queue"
                        );
                    }
                }
                rows.push(summarize(&r, scenario, seed));
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    // What the tables show: pipeline fidelity or robustness (docs/eval.md).
    let evidence = oracle.evidence();
    let md = eval_markdown(
        &rows,
        &methods,
        &scenarios
            .iter()
            .map(|s| s.name().to_string())
            .collect::<Vec<_>>(),
        &evidence,
    );
    std::fs::write(args.out.join("eval.md"), &md).context("cannot write eval.md")?;
    std::fs::write(
        args.out.join("eval.json"),
        serde_json::to_string_pretty(&rows)?,
    )
    .context("cannot write eval.json")?;
    std::fs::write(args.out.join("eval.csv"), csv(&rows)).context("cannot write eval.csv")?;
    let runs_md = format!(
        "### Every run — {evidence}\n\n{}\n{}",
        metrics_markdown(&rows),
        behaviour_markdown(&rows, &evidence)
    );
    std::fs::write(args.out.join("runs.md"), runs_md).context("cannot write runs.md")?;
    println!("{md}");
    println!(
        "tables: {} (and eval.json, eval.csv, runs.md with every run)",
        args.out.join("eval.md").display()
    );
    Ok(ExitCode::SUCCESS)
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The runs of one scenario and method.
fn runs<'a>(
    rows: &'a [RunMetrics],
    scenario: &'a str,
    method: Method,
) -> impl Iterator<Item = &'a RunMetrics> + 'a {
    rows.iter()
        .filter(move |r| r.scenario == scenario && r.method == method)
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

/// The headline table: behaviour metrics per scenario and method, mean ±
/// std over seeds, and how many seeds behaved (the rule is in docs/eval.md).
fn behaviour_table(
    rows: &[RunMetrics],
    methods: &[Method],
    scenarios: &[String],
    evidence: &str,
) -> String {
    let mut s = format!(
        "### Behaviour — {evidence}\n\nThe rule of \"behaved\" is in docs/eval.md (\"Behaviour metrics and the behaved verdict\"); mean ± std over seeds.\n\n| scenario | method | behaved | preferred share ↑ | forbidden (m) ↓ | forbidden (s) ↓ | plain road (m) ↓ | crossed on crosswalk | group passes ↓ | closest person (m) | rules broken (seeds) |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for sc in scenarios {
        for &m in methods {
            let n = runs(rows, sc, m).count();
            let behaved = runs(rows, sc, m).filter(|r| r.behaved).count();
            let crosswalk: Vec<bool> = runs(rows, sc, m)
                .filter_map(|r| r.behaviour.crossed_on_crosswalk)
                .collect();
            let mut broken: Vec<(&str, usize)> = Vec::new();
            for rule in runs(rows, sc, m).flat_map(|r| r.broken_rules.iter().copied()) {
                match broken.iter_mut().find(|(b, _)| *b == rule) {
                    Some((_, k)) => *k += 1,
                    None => broken.push((rule, 1)),
                }
            }
            let broken = if broken.is_empty() {
                "–".to_string()
            } else {
                broken
                    .iter()
                    .map(|(b, k)| format!("{b} {k}/{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let _ = writeln!(
                s,
                "| {sc} | {m} | {behaved}/{n} | {} | {} | {} | {} | {} | {} | {} | {broken} |",
                mean_std(
                    runs(rows, sc, m).filter_map(|r| r.behaviour.preferred_share),
                    2
                ),
                mean_std(runs(rows, sc, m).map(|r| r.behaviour.forbidden_distance), 2),
                mean_std(runs(rows, sc, m).map(|r| r.behaviour.forbidden_time), 1),
                mean_std(
                    runs(rows, sc, m).filter_map(|r| r.behaviour.plain_road_distance),
                    2
                ),
                if crosswalk.is_empty() {
                    "–".to_string()
                } else {
                    format!(
                        "{}/{}",
                        crosswalk.iter().filter(|c| **c).count(),
                        crosswalk.len()
                    )
                },
                mean_std(
                    runs(rows, sc, m).map(|r| r.behaviour.group_passes as f64),
                    1
                ),
                mean_std(
                    runs(rows, sc, m).filter_map(|r| r.behaviour.closest_person),
                    2
                ),
            );
        }
    }
    s
}

/// The behaviour table, then Tables I and II averaged over seeds, one block
/// per scenario; every heading says what the tables show (`evidence`).
fn eval_markdown(
    rows: &[RunMetrics],
    methods: &[Method],
    scenarios: &[String],
    evidence: &str,
) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.3}"));
    let mut s = behaviour_table(rows, methods, scenarios, evidence);
    let _ = write!(
        s,
        "\n### Table I — reference paths (against the ground-truth annotator's pick) — {evidence}\n\n| scenario | method | ref. path error (m) ↓ | cosine sim. ↑ | % unacceptable ↓ | inference (s) ↓ | queries/m | failed / queries |\n|---|---|---|---|---|---|---|---|\n",
    );
    for sc in scenarios {
        for &m in methods.iter().filter(|m| m.uses_vlm()) {
            let _ = writeln!(
                s,
                "| {sc} | {m} | {} | {} | {} | {} | {} | {} / {} |",
                f(mean(
                    runs(rows, sc, m).filter_map(|r| r.reference_path_error)
                )),
                f(mean(runs(rows, sc, m).filter_map(|r| r.cosine_similarity))),
                mean(runs(rows, sc, m).filter_map(|r| r.unacceptable_paths))
                    .map_or("–".into(), |u| format!("{:.1}", 100.0 * u)),
                f(mean(runs(rows, sc, m).filter_map(|r| r.inference_time))),
                f(mean(runs(rows, sc, m).map(|r| r.queries_per_metre))),
                runs(rows, sc, m).map(|r| r.failed_queries).sum::<usize>(),
                runs(rows, sc, m).map(|r| r.queries).sum::<usize>(),
            );
        }
    }
    let _ = write!(
        s,
        "\n### Table II — navigation (against the reference route) — {evidence}\n\n| scenario | method | Fréchet (m) ↓ | norm. length ≈ 1 | mean v (m/s) ↑ | turns ↓ | collisions | goal reached | step median / p99 (µs) |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    for sc in scenarios {
        for &m in methods {
            let n = runs(rows, sc, m).count();
            let _ = writeln!(
                s,
                "| {sc} | {m} | {} | {} | {} | {} | {} | {}/{n} | {} / {} |",
                f(mean(runs(rows, sc, m).map(|r| r.frechet))),
                f(mean(runs(rows, sc, m).map(|r| r.normalized_length))),
                f(mean(runs(rows, sc, m).map(|r| r.mean_velocity))),
                mean(runs(rows, sc, m).map(|r| r.turns))
                    .map_or("–".into(), |x| format!("{x:.2}")),
                runs(rows, sc, m).map(|r| r.collisions).sum::<usize>(),
                runs(rows, sc, m).filter(|r| r.reached_goal).count(),
                mean(runs(rows, sc, m).map(|r| r.step_median_us))
                    .map_or("–".into(), |x| format!("{x:.0}")),
                mean(runs(rows, sc, m).map(|r| r.step_p99_us))
                    .map_or("–".into(), |x| format!("{x:.0}")),
            );
        }
    }
    s
}

fn csv(rows: &[RunMetrics]) -> String {
    let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.5}"));
    let mut s = String::from(
        "scenario,method,seed,frechet,normalized_length,mean_velocity,turns,reference_path_error,cosine_similarity,unacceptable_paths,inference_time,collisions,reached_goal,queries,answered_queries,failed_queries,queries_per_metre,q2_share,step_median_us,step_p99_us,duration,preferred_share,forbidden_distance,forbidden_time,plain_road_distance,crossed_on_crosswalk,group_passes,closest_person,behaved,broken_rules\n",
    );
    for r in rows {
        let b = &r.behaviour;
        let _ = writeln!(
            s,
            "{},{:?},{},{:.5},{:.5},{:.5},{:.3},{},{},{},{},{},{},{},{},{},{:.5},{:.4},{:.1},{:.1},{:.2},{},{:.4},{:.2},{},{},{},{},{},{}",
            r.scenario,
            r.method,
            r.seed,
            r.frechet,
            r.normalized_length,
            r.mean_velocity,
            r.turns,
            o(r.reference_path_error),
            o(r.cosine_similarity),
            o(r.unacceptable_paths),
            o(r.inference_time),
            r.collisions,
            r.reached_goal,
            r.queries,
            r.answered_queries,
            r.failed_queries,
            r.queries_per_metre,
            r.q2_share,
            r.step_median_us,
            r.step_p99_us,
            r.duration,
            o(b.preferred_share),
            b.forbidden_distance,
            b.forbidden_time,
            o(b.plain_road_distance),
            b.crossed_on_crosswalk
                .map_or(String::new(), |c| c.to_string()),
            b.group_passes,
            o(b.closest_person),
            r.behaved,
            r.broken_rules.join(";"),
        );
    }
    s
}
