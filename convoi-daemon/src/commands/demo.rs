//! `convoi demo`: CoNVOI and plain DWA through one scenario of the built-in
//! simulator, with a trajectory plot, the marked image of each query, and a
//! metrics table.

use super::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_daemon::pipeline::clip_perception::ClipPerception;
use convoi_daemon::pipeline::http_vlm::HttpVlm;
use convoi_daemon::report::plot::{Series, plot_trajectories};
use convoi_daemon::simulation::{
    self, Method, Oracle, RunMetrics, RunOptions, RunResult, SimRecorder, summarize,
};
use convoi_sim::{Annotator, ErrorModel, ErrorProfile, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;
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

/// The scenario `convoi demo` drives without `--scenario`.
pub const DEFAULT_SCENARIO: &str = "corridor_right";

/// Finds a built-in scenario by name, or loads a scenario file.
pub fn find_scenario(name: &str) -> Result<Scenario> {
    let builtin = convoi_sim::builtin_scenarios();
    if let Some((_, s)) = builtin.iter().find(|(n, _)| n == name) {
        return Ok(s.clone());
    }
    let path = Path::new(name);
    if path.exists() {
        return Scenario::load(path)
            .with_context(|| format!("cannot load scenario {}", path.display()));
    }
    let names: Vec<_> = builtin.iter().map(|(n, _)| n.as_str()).collect();
    Err(anyhow!(
        "no scenario \"{name}\": built-in ones are {}; or give a path to a scenario file",
        names.join(", ")
    ))
}

/// The `[vlm]` providers, ready to answer the simulator's queries (fails
/// when a key is missing; the error names where it was looked for).
pub fn live_vlm(vlm: &convoi_core::config::VlmSection) -> Result<HttpVlm> {
    let client = convoi_vlm::VlmClient::from_config(vlm).context("setting up [vlm]")?;
    HttpVlm::new(client).context("cannot start the VLM's async runtime")
}

/// CLIP from the platform's `[clip]` (paths relative to `base`), and how to
/// name the context detector in reports; ground truth when none is
/// configured or it cannot be loaded (the reason is part of the name).
pub fn clip_perception(
    platform: &convoi_core::config::PlatformConfig,
    base: &Path,
    catalogue: &convoi_core::config::Catalogue,
) -> (Option<Arc<Mutex<ClipPerception>>>, String) {
    const TRUTH: &str = "the scenario's ground truth (a stand-in for CLIP)";
    match ClipPerception::load(&platform.clip, base, catalogue) {
        Ok(Some(c)) => {
            let name = format!("CLIP ({})", c.models());
            (Some(Arc::new(Mutex::new(c))), name)
        }
        Ok(None) => (None, TRUTH.to_string()),
        Err(e) => {
            tracing::warn!("CLIP cannot be used, context detection falls back: {e}");
            (None, format!("{TRUTH}; [clip] cannot be used: {e}"))
        }
    }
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
        match live_vlm(&platform.vlm) {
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
    let clip = clip_perception(&platform, base, &catalogue);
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
            convoi_daemon::report::live_view::start(addr, "convoi demo")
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
                Box::new(convoi_daemon::report::live_view::LiveTap(l)) as Box<dyn convoi_bag::Tap>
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
    write_csv(&out.join("reference_route.csv"), scenario.reference_route())?;
    write_csv(&out.join("convoi.csv"), &results[0].trajectory)?;
    write_csv(&out.join("dwa.csv"), &results[1].trajectory)?;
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
    println!(
        "marked images of the {} queries ({} answered, {} failed, {} still waiting at the end): {}",
        m.queries,
        m.answered_queries,
        m.failed_queries,
        m.queries
            .saturating_sub(m.answered_queries + m.failed_queries),
        out.join("queries").display()
    );
    println!(
        "metrics: {} and metrics.json; paths as CSV: convoi.csv, dwa.csv, reference_route.csv; CoNVOI's decisions (context, queries, answers, extrapolations): decisions.jsonl; CoNVOI's run as MCAP (open it in Foxglove): run.mcap",
        out.join("metrics.md").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The scenario's terrain and obstacles as plot polygons, in map colours.
pub fn scenario_regions(scenario: &Scenario) -> Vec<convoi_daemon::report::plot::Region> {
    use convoi_daemon::report::plot::Region;
    use convoi_sim::Terrain;
    let terrain = |t: Terrain| match t {
        Terrain::IndoorFloor => (236, 230, 214),
        Terrain::Sidewalk => (212, 212, 212),
        Terrain::Grass => (178, 214, 150),
        Terrain::Gravel => (214, 196, 160),
        Terrain::Road => (120, 120, 128),
        Terrain::Crosswalk => (245, 245, 245),
    };
    let mut out: Vec<Region> = scenario
        .regions()
        .iter()
        .map(|r| Region {
            polygon: r.polygon.points().to_vec(),
            color: terrain(r.terrain),
        })
        .collect();
    out.extend(scenario.obstacles().iter().map(|o| Region {
        polygon: o.polygon.points().to_vec(),
        color: (o.color[0], o.color[1], o.color[2]),
    }));
    // Walls as thin quadrilaterals.
    for w in scenario.walls() {
        for seg in w.points.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            out.push(Region {
                polygon: band(a, b, 0.05),
                color: (60, 60, 60),
            });
        }
    }
    // Painted lines (crosswalk stripes, kerbs), dashed as painted.
    for line in scenario.lines() {
        let color = (line.color[0], line.color[1], line.color[2]);
        for seg in line.points.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let length = (b.0 - a.0).hypot(b.1 - a.1);
            let (dash, gap) = if line.dash > 0.0 {
                (line.dash, line.gap)
            } else {
                (length, 0.0)
            };
            let mut s0 = 0.0;
            while s0 < length && dash > 0.0 {
                let s1 = (s0 + dash).min(length);
                let at = |s: f64| {
                    (
                        a.0 + (b.0 - a.0) * s / length,
                        a.1 + (b.1 - a.1) * s / length,
                    )
                };
                out.push(Region {
                    polygon: band(at(s0), at(s1), 0.5 * line.width),
                    color,
                });
                s0 = s1 + gap.max(0.0);
            }
        }
    }
    // People standing in groups, and where each walker starts.
    for g in scenario.groups() {
        for &m in &g.members {
            out.push(Region {
                polygon: disc(m, g.radius),
                color: (230, 120, 20),
            });
        }
    }
    for w in scenario.walkers() {
        if let Some(&p) = w.path.first() {
            out.push(Region {
                polygon: disc(p, w.radius),
                color: (w.color[0], w.color[1], w.color[2]),
            });
        }
    }
    // Detour signs: an orange panel seen from above, with a tick on the arrow's side.
    for sign in scenario.signs() {
        let (c, s) = (sign.facing.cos(), sign.facing.sin());
        let half = 0.5 * sign.width;
        let (left, right) = (
            (sign.position.0 - s * half, sign.position.1 + c * half),
            (sign.position.0 + s * half, sign.position.1 - c * half),
        );
        out.push(Region {
            polygon: band(left, right, 0.06),
            color: (245, 130, 0),
        });
        // Seen from the front (facing the panel), the viewer's left is the panel's right.
        let tip = match sign.arrow {
            convoi_sim::Arrow::Left => right,
            convoi_sim::Arrow::Right => left,
        };
        out.push(Region {
            polygon: disc(tip, 0.12),
            color: (245, 130, 0),
        });
    }
    out
}

/// The scenario's behaviour regions as closed dashed outlines: preferred
/// ground in green, forbidden ground in red (one legend row each).
pub fn behaviour_outlines(scenario: &Scenario) -> Vec<Series> {
    use convoi_sim::BehaviourKind;
    let mut labelled = [false, false];
    scenario
        .behaviour_regions()
        .iter()
        .map(|b| {
            let (k, label, color) = match b.kind {
                BehaviourKind::Preferred => (0, "preferred ground (the rules)", (120, 170, 40)),
                BehaviourKind::Forbidden => (1, "forbidden ground (the rules)", (190, 40, 150)),
            };
            let mut points = b.polygon.points().to_vec();
            if let Some(&first) = points.first() {
                points.push(first);
            }
            let label = if labelled[k] {
                String::new()
            } else {
                labelled[k] = true;
                label.to_string()
            };
            Series {
                label,
                color,
                points,
                dashed: true,
            }
        })
        .collect()
}

/// The walkers' tracks as dashed lines (where the moving people go).
pub fn walker_tracks(scenario: &Scenario) -> Vec<Series> {
    scenario
        .walkers()
        .iter()
        .enumerate()
        .map(|(i, w)| Series {
            label: if i == 0 {
                "pedestrian tracks".into()
            } else {
                String::new()
            },
            color: (w.color[0], w.color[1], w.color[2]),
            points: w.path.clone(),
            dashed: true,
        })
        .collect()
}

/// The quadrilateral of a band `half_width` either side of segment a–b.
fn band(a: (f64, f64), b: (f64, f64), half_width: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let n = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / n * half_width, dx / n * half_width);
    vec![
        (a.0 + nx, a.1 + ny),
        (b.0 + nx, b.1 + ny),
        (b.0 - nx, b.1 - ny),
        (a.0 - nx, a.1 - ny),
    ]
}

/// A disc of radius `r` around `c` as a 16-gon.
fn disc(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..16)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

fn write_csv(path: &Path, points: &[(f64, f64)]) -> Result<()> {
    let mut s = String::from("x,y\n");
    for (x, y) in points {
        let _ = writeln!(s, "{x:.4},{y:.4}");
    }
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

/// The behaviour metrics and the behaved verdict as a Markdown table with
/// its heading (one row per run); `evidence` says what it shows
/// (`simulation::evidence`).
pub fn behaviour_markdown(rows: &[RunMetrics], evidence: &str) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.2}"));
    let mut s = format!(
        "### Behaviour — {evidence}\n\n| scenario | method | seed | behaved | preferred share | forbidden (m) | forbidden (s) | plain road (m) | crossed on crosswalk | group passes | closest person (m) | why not |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for m in rows {
        let b = &m.behaviour;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.2} | {:.1} | {} | {} | {} | {} | {} |",
            m.scenario,
            m.method,
            m.seed,
            if m.behaved { "yes" } else { "no" },
            f(b.preferred_share),
            b.forbidden_distance,
            b.forbidden_time,
            f(b.plain_road_distance),
            b.crossed_on_crosswalk
                .map_or("–", |c| if c { "yes" } else { "no" }),
            b.group_passes,
            f(b.closest_person),
            if m.behaviour_failures.is_empty() {
                "–".to_string()
            } else {
                m.behaviour_failures.join("; ")
            },
        );
    }
    s
}

/// The metrics as a Markdown table (one row per run).
pub fn metrics_markdown(rows: &[RunMetrics]) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.3}"));
    let mut s = String::from(
        "| scenario | method | Fréchet (m) | norm. length | mean v (m/s) | turns | ref. path error (m) | cosine sim. | % unacceptable | inference (s) | queries | failed | queries/m | collisions | goal | step median / p99 (µs) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for m in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.2} | {} | {} | {} | {} | {} | {} | {:.3} | {} | {} | {:.0} / {:.0} |",
            m.scenario,
            m.method,
            m.frechet,
            m.normalized_length,
            m.mean_velocity,
            m.turns,
            f(m.reference_path_error),
            f(m.cosine_similarity),
            m.unacceptable_paths
                .map_or("–".into(), |u| format!("{:.0}", 100.0 * u)),
            f(m.inference_time),
            m.queries,
            m.failed_queries,
            m.queries_per_metre,
            m.collisions,
            if m.reached_goal { "yes" } else { "no" },
            m.step_median_us,
            m.step_p99_us
        );
    }
    s
}
