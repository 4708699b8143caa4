//! `convoi eval`: every scenario × method × seed in the simulator, tables
//! shaped like the paper's Table I and Table II, as CSV, JSON and Markdown.

use crate::commands::demo::{find_scenario, metrics_markdown};
use crate::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_daemon::simulation::{self, Method, Oracle, RunMetrics, RunOptions, summarize};
use convoi_sim::Annotator;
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
    /// Start queries early so that answers arrive before the path runs out.
    #[arg(long)]
    pub predictive: bool,
    /// Ask the [vlm] providers of this platform file instead of the ground-truth
    /// annotator (runs in real time while a query is in flight).
    #[arg(long)]
    pub vlm: Option<PathBuf>,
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
        None => Oracle::Annotator(Annotator::new(args.latency)),
    };
    println!(
        "convoi eval: {} scenarios × {} methods × {} seeds{}; VLM: {}; context: scenario ground truth (a stand-in for CLIP)",
        scenarios.len(),
        methods.len(),
        args.seeds,
        if args.predictive {
            ", predictive queries"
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
        let (_, platform) = simulation::platform_for(scenario.family()).map_err(|e| anyhow!(e))?;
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
                    predictive: args.predictive,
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
    let md = eval_markdown(
        &rows,
        &methods,
        &scenarios
            .iter()
            .map(|s| s.name().to_string())
            .collect::<Vec<_>>(),
    );
    std::fs::write(args.out.join("eval.md"), &md).context("cannot write eval.md")?;
    std::fs::write(
        args.out.join("eval.json"),
        serde_json::to_string_pretty(&rows)?,
    )
    .context("cannot write eval.json")?;
    std::fs::write(args.out.join("eval.csv"), csv(&rows)).context("cannot write eval.csv")?;
    std::fs::write(args.out.join("runs.md"), metrics_markdown(&rows))
        .context("cannot write runs.md")?;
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

/// Tables I and II averaged over seeds, one block per scenario.
fn eval_markdown(rows: &[RunMetrics], methods: &[Method], scenarios: &[String]) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.3}"));
    let mut s = String::from(
        "### Table I — reference paths (against the ground-truth annotator's pick)\n\n| scenario | method | ref. path error (m) ↓ | cosine sim. ↑ | % unacceptable ↓ | inference (s) ↓ | queries/m | failed / queries |\n|---|---|---|---|---|---|---|---|\n",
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
    s.push_str("\n### Table II — navigation (against the reference route)\n\n| scenario | method | Fréchet (m) ↓ | norm. length ≈ 1 | mean v (m/s) ↑ | turns ↓ | collisions | goal reached | step median / p99 (µs) |\n|---|---|---|---|---|---|---|---|---|\n");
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
        "scenario,method,seed,frechet,normalized_length,mean_velocity,turns,reference_path_error,cosine_similarity,unacceptable_paths,inference_time,collisions,reached_goal,queries,answered_queries,failed_queries,queries_per_metre,q2_share,step_median_us,step_p99_us,duration\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:?},{},{:.5},{:.5},{:.5},{:.3},{},{},{},{},{},{},{},{},{},{:.5},{:.4},{:.1},{:.1},{:.2}",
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
            r.duration
        );
    }
    s
}
