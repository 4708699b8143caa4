//! `convoi eval`: every scenario × method × seed in the simulator, tables
//! shaped like the paper's Table I and Table II, as CSV, JSON and Markdown.

use super::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_daemon::pipeline::http_vlm::HttpVlm;
use convoi_daemon::report::eval_tables::eval_markdown;
use convoi_daemon::report::run_tables::{behaviour_markdown, metrics_csv, metrics_markdown};
use convoi_daemon::simulation::scenarios::find_scenario;
use convoi_daemon::simulation::{self, Method, Oracle, RunMetrics, RunOptions, summarize};
use convoi_sim::{Annotator, ErrorModel, ErrorProfile};
use indicatif::{ProgressBar, ProgressStyle};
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
    /// Drive every parsable answer, as the paper does: no answer check,
    /// whatever the platform's `reference.check_answers` says.
    #[arg(long)]
    pub no_answer_check: bool,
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
    /// Write every `--plan-input-every`th planning step of all runs to this
    /// file, for the planner's equality test (docs/planner.md).
    #[arg(long, value_name = "FILE", hide = true)]
    pub record_plan_inputs: Option<PathBuf>,
    /// With `--record-plan-inputs`: keep one planning step in this many.
    #[arg(long, value_name = "N", default_value_t = 20, hide = true, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub plan_input_every: u32,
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
        .map(|n| find_scenario(n).map_err(anyhow::Error::new))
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
                HttpVlm::from_config(&loaded.platform.vlm)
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
        "convoi eval: {} scenarios × {} methods × {} seeds{}{}; VLM: {}; context: scenario ground truth (a stand-in for CLIP)",
        scenarios.len(),
        methods.len(),
        args.seeds,
        if args.no_predictive {
            ", no predictive queries"
        } else {
            ""
        },
        if args.no_answer_check {
            ", no answer check"
        } else {
            ", answer check on"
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
    let plan_inputs = args
        .record_plan_inputs
        .as_ref()
        .map(|_| simulation::PlanInputLog::new(args.plan_input_every as usize));
    let mut rows: Vec<RunMetrics> = Vec::new();
    for scenario in &scenarios {
        let (_, mut platform) =
            simulation::platform_for(scenario.family()).map_err(|e| anyhow!(e))?;
        if args.no_predictive {
            platform.reference.predictive = false;
        }
        if args.no_answer_check {
            platform.reference.check_answers = false;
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
                    plan_inputs: plan_inputs.clone(),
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
    if let (Some(path), Some(log)) = (&args.record_plan_inputs, &plan_inputs) {
        let records = log.records();
        std::fs::write(path, records.encode())
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "planning inputs: {} steps ({} setups) in {}",
            records.records.len(),
            records.setups.len(),
            path.display()
        );
    }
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
    std::fs::write(args.out.join("eval.csv"), metrics_csv(&rows))
        .context("cannot write eval.csv")?;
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
