//! `convoi demo`: CoNVOI and plain DWA through one scenario of the built-in
//! simulator, with a trajectory plot, the marked image of each query, and a
//! metrics table.

use super::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_daemon::pipeline::clip_perception::ClipPerception;
use convoi_daemon::pipeline::decisions::DecisionRecord;
use convoi_daemon::pipeline::http_vlm::HttpVlm;
use convoi_daemon::report::plot::{Series, plot_trajectories};
use convoi_daemon::report::run_tables::{behaviour_markdown, metrics_markdown, path_csv};
use convoi_daemon::report::scenario_layers::{behaviour_outlines, scenario_regions, walker_tracks};
use convoi_daemon::simulation::scenarios::{DEFAULT_SCENARIO, find_scenario};
use convoi_daemon::simulation::{
    self, Method, Oracle, RunMetrics, RunOptions, RunResult, SimRecorder, summarize,
};
use convoi_sim::{Annotator, ErrorModel, ErrorProfile};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

/// Arguments of `convoi demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// A built-in scenario name (see docs/scenarios.md) or a scenario file.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Where to write the plot, marked images and metrics.
    #[arg(long, default_value = "convoi-demo")]
    pub out: PathBuf,
    /// Platform file (default: the built-in TurtleBot 2 indoors, Spot outdoors).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of the simulated sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated VLM latency in seconds, 0 to 120 (default: reference.t_query).
    #[arg(long, value_parser = super::values::latency_s, allow_negative_numbers = true)]
    pub latency: Option<f64>,
    /// The paper's fixed d_thresh only: no predictive querying, whatever
    /// the platform's `reference.predictive` says.
    #[arg(long)]
    pub no_predictive: bool,
    /// Drive every parsable answer, as the paper does: no answer check,
    /// whatever the platform's `reference.check_answers` says.
    #[arg(long)]
    pub no_answer_check: bool,
    /// Use the ground-truth annotator (a stand-in) even when [vlm] providers are configured.
    #[arg(long)]
    pub annotator: bool,
    /// Wrap the ground-truth annotator's answers in the VLM error model, a
    /// stand-in for a VLM's mistakes calibrated to the paper's Table I:
    /// none (the annotator as it is), gpt4v, no-mmvm or no-cbp (docs/eval.md
    /// lists each profile's rates). A profile other than none implies the
    /// stand-in (like --annotator) and draws the latencies (`--latency`
    /// applies to `none` only).
    #[arg(long, value_name = "PROFILE", default_value = "none", value_parser = ErrorProfile::parse)]
    pub vlm_model: ErrorProfile,
    /// Give up a run after this many sim seconds (up to 3600).
    #[arg(long, default_value_t = 120.0, value_parser = super::values::timeout_s, allow_negative_numbers = true)]
    pub timeout: f64,
    /// Serve CoNVOI's run live over the Foxglove WebSocket protocol at this
    /// address (default 127.0.0.1:8765) and run it in real time, to watch it
    /// in Foxglove ("Open connection", ws://ADDR).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<std::net::SocketAddr>,
    /// Inject a fault: KIND[=VALUE]@START[-END] in sim seconds, e.g.
    /// lidar_nan@10-15, vlm_slow=30@0-60 (repeatable; docs/faults.md lists
    /// the kinds). Added to the scenario's own `faults`.
    #[arg(long = "fault", value_name = "KIND[=VALUE]@START[-END]")]
    pub faults: Vec<convoi_sim::faults::Fault>,
}

/// CLIP from the platform's `[clip]` (paths relative to `base`), and how to
/// name the context detector in reports; ground truth when none is
/// configured or it cannot be loaded (the reason is part of the name).
fn context_detection(
    platform: &convoi_core::config::PlatformConfig,
    base: &Path,
    catalogue: &convoi_core::config::Catalogue,
) -> (Option<Arc<Mutex<ClipPerception>>>, String) {
    const TRUTH: &str = "the scenario's ground truth (a stand-in for CLIP)";
    match ClipPerception::load_shared(&platform.clip, base, catalogue) {
        Ok(Some(clip)) => (Some(clip.perception), clip.name),
        Ok(None) => (None, TRUTH.to_string()),
        Err(e) => {
            tracing::warn!("CLIP cannot be used, context detection falls back: {e}");
            (None, format!("{TRUTH}; [clip] cannot be used: {e}"))
        }
    }
}

/// Writes `points` as `x,y` CSV to `path`.
fn write_path_csv(path: &Path, points: &[(f64, f64)]) -> Result<()> {
    std::fs::write(path, path_csv(points))
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<ExitCode> {
    let scenario = find_scenario(args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO))?;
    let (platform_name, mut platform, catalogue) = match &args.config {
        Some(path) => {
            let loaded = config_file::load(path)?;
            (
                path.display().to_string(),
                loaded.platform,
                loaded.catalogue,
            )
        }
        None => {
            let (name, p) = simulation::platform_for(scenario.family()).map_err(|e| anyhow!(e))?;
            (
                format!("built-in {name}"),
                p,
                simulation::catalogue().map_err(|e| anyhow!(e))?,
            )
        }
    };
    if args.no_predictive {
        platform.reference.predictive = false;
    }
    if args.no_answer_check {
        platform.reference.check_answers = false;
    }
    let stand_in = || {
        let annotator = Annotator::new(args.latency.unwrap_or(platform.reference.t_query));
        match args.vlm_model {
            ErrorProfile::None => Oracle::Annotator(annotator),
            profile => Oracle::ErrorModel {
                annotator,
                model: ErrorModel::new(profile),
            },
        }
    };
    // A configured provider whose key is at hand answers; else the stand-in, saying why.
    let (oracle, why) = if platform.vlm.provider.is_empty() {
        (
            stand_in(),
            Some("no [vlm] provider is configured".to_string()),
        )
    } else if args.annotator {
        (stand_in(), Some("--annotator was given".to_string()))
    } else if args.vlm_model != ErrorProfile::None {
        (
            stand_in(),
            Some(format!("--vlm-model {} was given", args.vlm_model)),
        )
    } else {
        match HttpVlm::from_config(&platform.vlm).map_err(anyhow::Error::new) {
            Ok(vlm) => (Oracle::Vlm(vlm), None),
            Err(e) => (
                stand_in(),
                Some(format!(
                    "the configured VLM cannot be used: {}",
                    super::error_text::error_text(&e)
                )),
            ),
        }
    };
    println!(
        "convoi demo: scenario {} ({:?}), platform {platform_name}",
        scenario.name(),
        scenario.family()
    );
    println!("VLM: {}", oracle.describe());
    // What the tables show: pipeline fidelity or robustness (docs/eval.md).
    let evidence = oracle.evidence();
    if let Some(why) = why {
        println!("note: using the stand-in because {why}");
    }
    let base = args
        .config
        .as_deref()
        .and_then(Path::parent)
        .unwrap_or_else(|| Path::new("."));
    let clip = context_detection(&platform, base, &catalogue);
    println!("context detection: {}", clip.1);
    let out = &args.out;
    std::fs::create_dir_all(out.join("queries"))
        .with_context(|| format!("cannot create {}", out.display()))?;

    if !(args.timeout > 0.0 && args.timeout.is_finite()) {
        return Err(anyhow!(
            "--timeout must be a positive number of seconds, not {}",
            args.timeout
        ));
    }
    let faults = simulation::fault_plan(&scenario, &args.faults);
    if !faults.is_empty() {
        let list: Vec<String> = faults.faults().iter().map(|f| f.to_string()).collect();
        println!("faults injected on purpose: {}", list.join(", "));
    }
    let options = RunOptions {
        seed: args.seed,
        timeout: args.timeout,
        clip: clip.0,
        faults,
        ..RunOptions::new(oracle)
    };
    let bar = ProgressBar::new((2.0 * options.timeout) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg:28} [{bar:40}] {pos:>4}/{len} sim s ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut results: Vec<RunResult> = Vec::new();
    // CoNVOI's run is recorded as MCAP (the form `convoi run --record` writes).
    let mcap = out.join("run.mcap");
    let live = match args.live {
        Some(addr) => Some(
            convoi_daemon::pipeline::live_view::start(
                addr,
                convoi_daemon::pipeline::live_view::options("convoi demo"),
            )
            .with_context(|| format!("--live {addr}"))?,
        ),
        None => None,
    };
    let recorder = convoi_bag::Recorder::start_with(
        convoi_bag::Target::File(convoi_bag::BagWriter::create(
            &mcap,
            convoi_bag::BagOptions::default(),
        )?),
        convoi_bag::RecorderOptions {
            capacity: 1 << 16,
            exclude: Default::default(),
            tap: live.clone().map(|l| {
                Box::new(convoi_daemon::pipeline::live_view::LiveTap(l)) as Box<dyn convoi_bag::Tap>
            }),
            on_start: None,
        },
    )?;
    if let Some(l) = &live {
        bar.suspend(|| {
            println!(
                "live view: ws://{} — open it in Foxglove (\"Open connection\"); CoNVOI's run goes in real time",
                l.local_addr()
            )
        });
    }
    for (k, method) in [Method::Convoi, Method::Dwa].into_iter().enumerate() {
        bar.set_message(format!("{method}"));
        let base = k as f64 * options.timeout;
        let options = RunOptions {
            record: (method == Method::Convoi)
                .then(|| recorder.handle().map(SimRecorder::new))
                .flatten(),
            real_time: live.is_some() && method == Method::Convoi,
            ..options.clone()
        };
        let r = simulation::run(
            &scenario,
            &platform,
            &catalogue,
            method,
            &options,
            &mut |t| bar.set_position((base + t) as u64),
        )
        .map_err(|e| anyhow!(e))?;
        bar.set_position(((k + 1) as f64 * options.timeout) as u64);
        results.push(r);
    }
    bar.finish_and_clear();
    let dropped = recorder
        .stats()
        .dropped
        .load(std::sync::atomic::Ordering::Relaxed);
    recorder
        .finish()
        .with_context(|| format!("cannot finish {}", mcap.display()))?;
    if dropped > 0 {
        tracing::warn!(
            "{dropped} messages did not fit the recording queue and are not in run.mcap"
        );
    }

    let metrics: Vec<RunMetrics> = results
        .iter()
        .map(|r| summarize(r, &scenario, args.seed))
        .collect();
    let plot = out.join("trajectories.png");
    let series = vec![
        Series {
            label: "reference route (careful human)".into(),
            color: (210, 30, 30),
            points: scenario.reference_route().to_vec(),
            dashed: true,
        },
        Series {
            label: "CoNVOI".into(),
            color: (20, 150, 40),
            points: results[0].trajectory.clone(),
            dashed: false,
        },
        Series {
            label: "DWA".into(),
            color: (30, 80, 220),
            points: results[1].trajectory.clone(),
            dashed: false,
        },
    ];
    let regions = scenario_regions(&scenario);
    // The rules' outlines first, so that the runs are drawn over them.
    let mut series_all = behaviour_outlines(&scenario);
    series_all.extend(series);
    let mut series = series_all;
    series.extend(walker_tracks(&scenario));
    let start = scenario.start();
    plot_trajectories(
        &plot,
        &format!("{}: CoNVOI vs DWA", scenario.name()),
        &regions,
        &series,
        &[((start.x, start.y), "start"), (scenario.goal(), "goal")],
    )
    .map_err(|e| anyhow!("cannot draw {}: {e}", plot.display()))?;
    for (i, q) in results[0].queries.iter().enumerate() {
        let p = out
            .join("queries")
            .join(format!("query_{:02}_t{:05.1}.png", i + 1, q.t));
        q.marked
            .save(&p)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    write_path_csv(&out.join("reference_route.csv"), scenario.reference_route())?;
    write_path_csv(&out.join("convoi.csv"), &results[0].trajectory)?;
    write_path_csv(&out.join("dwa.csv"), &results[1].trajectory)?;
    let table = format!(
        "### Metrics — {evidence}\n\n{}\n{}",
        metrics_markdown(&metrics),
        behaviour_markdown(&metrics, &evidence)
    );
    std::fs::write(out.join("metrics.md"), &table).context("cannot write metrics.md")?;
    std::fs::write(
        out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?,
    )
    .context("cannot write metrics.json")?;
    let mut decisions = String::new();
    for record in &results[0].records {
        decisions.push_str(&serde_json::to_string(record)?);
        decisions.push('\n');
    }
    std::fs::write(out.join("decisions.jsonl"), decisions)
        .context("cannot write decisions.jsonl")?;

    println!("\n{table}");
    println!("trajectories: {}", plot.display());
    let m = &metrics[0];
    let reasked = results[0]
        .records
        .iter()
        .filter(|r| {
            matches!(
                r,
                DecisionRecord::Rejected {
                    asked_again: true,
                    ..
                }
            )
        })
        .count();
    println!(
        "marked images of the {} queries ({} answered, {} failed, {} rejected by the answer check and asked again, {} still waiting at the end): {}",
        m.queries,
        m.answered_queries,
        m.failed_queries,
        reasked,
        m.queries
            .saturating_sub(m.answered_queries + m.failed_queries + reasked),
        out.join("queries").display()
    );
    println!(
        "metrics: {} and metrics.json; paths as CSV: convoi.csv, dwa.csv, reference_route.csv; CoNVOI's decisions (context, queries, answers, extrapolations): decisions.jsonl; CoNVOI's run as MCAP (open it in Foxglove): run.mcap",
        out.join("metrics.md").display()
    );
    Ok(ExitCode::SUCCESS)
}
