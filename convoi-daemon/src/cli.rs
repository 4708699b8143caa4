//! The command line.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// CoNVOI: context-aware robot navigation with vision-language models.
#[derive(Debug, Parser)]
#[command(name = "convoi", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate platform files and context catalogues: prints "ok" or every problem, exit 1 on problems.
    CheckConfig(CheckConfigArgs),
    /// Number the free space of one camera image (for tuning a camera): writes the marked PNG and its marker table as JSON.
    Mark(MarkArgs),
    /// The main job: CoNVOI and plain DWA through a scenario of the built-in simulator, with plots and metrics.
    Demo(DemoArgs),
    /// Every scenario × method in the simulator: tables like the paper's Table I and II (CSV, JSON, Markdown).
    Eval(EvalArgs),
    /// Compare a candidate path with a reference path (CSV `x,y`): discrete Fréchet distance, lengths, normalised length.
    ComparePaths(ComparePathsArgs),
    /// Query the large VLM by hand: `convoi vlm ask` prints the marker numbers, latency, provider and raw answer.
    Vlm(crate::vlm_ask::VlmArgs),
    /// The daemon on the robot: ROS 2 over DDS, the real-time control thread, sd_notify (see docs/robot.md).
    Run(crate::commands::run::RunArgs),
    /// The built-in simulator's tools: `convoi sim render` writes a scenario's camera view and top-down map; `convoi sim serve` runs it as a ROS 2 robot.
    Sim(SimArgs),
    /// CLIP by hand: `convoi clip tokenize TEXT`, `convoi clip preprocess IMAGE --npy OUT`.
    Clip(crate::clip_cmd::ClipArgs),
    /// Model downloads: `convoi models fetch [NAME...]` (resumes, verifies size and sha256), `convoi models list`.
    Models(crate::models_cmd::ModelsArgs),
}

/// Arguments of `convoi check-config`.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// Platform TOML files or context catalogues (the kind is recognised from the content).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// Arguments of `convoi mark`.
#[derive(Debug, clap::Args)]
pub struct MarkArgs {
    /// Platform TOML (camera, grid, marking).
    #[arg(long)]
    pub config: PathBuf,
    /// Camera image (PNG or JPEG), rectified.
    #[arg(long)]
    pub image: PathBuf,
    /// LaserScan as JSON with the sensor_msgs/LaserScan field names.
    #[arg(long)]
    pub scan: PathBuf,
    /// Where to write the marked PNG; the marker table goes beside it as .json.
    #[arg(long)]
    pub out: PathBuf,
    /// Context whose marker rows to use (default: the platform's).
    #[arg(long)]
    pub context: Option<String>,
    /// The "no MMVM" ablation: number every candidate, obstacles included.
    #[arg(long)]
    pub no_mmvm: bool,
}

/// Arguments of `convoi compare-paths`.
#[derive(Debug, clap::Args)]
pub struct ComparePathsArgs {
    /// The reference path (e.g. a teleoperated drive), CSV with header `x,y`, metres.
    #[arg(long)]
    pub reference: PathBuf,
    /// The path to compare, same format.
    #[arg(long)]
    pub candidate: PathBuf,
    /// Print one JSON object (keys: frechet, reference_length, candidate_length, normalized_length, …).
    #[arg(long)]
    pub json: bool,
}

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
    /// Simulated VLM latency in seconds (default: reference.t_query).
    #[arg(long)]
    pub latency: Option<f64>,
    /// Start queries early so that answers arrive before the path runs out.
    #[arg(long)]
    pub predictive: bool,
    /// Use the ground-truth annotator (a stand-in) even when [vlm] providers are configured.
    #[arg(long)]
    pub annotator: bool,
    /// Give up a run after this many sim seconds.
    #[arg(long, default_value_t = 120.0)]
    pub timeout: f64,
}

/// Arguments of `convoi eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Scenario names or files (default: every built-in scenario).
    #[arg(long, num_args = 1..)]
    pub scenarios: Vec<String>,
    /// Methods (default: all five).
    #[arg(long, value_enum, num_args = 1..)]
    pub methods: Vec<convoi_daemon::simulation::Method>,
    /// Seeds per scenario and method.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Simulated VLM latency, seconds.
    #[arg(long, default_value_t = 5.0)]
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
}

/// Arguments of `convoi sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: SimCommand,
}

/// Subcommands of `convoi sim`.
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Write the camera view (and optionally the top-down map) of a scenario as PNG.
    Render(SimRenderArgs),
    /// Run a scenario as a ROS 2 robot over DDS in real time: scan, odometry, camera, goal and /tf out, cmd_vel in.
    Serve(crate::commands::sim_serve::SimServeArgs),
}

/// Arguments of `convoi sim render`.
#[derive(Debug, clap::Args)]
pub struct SimRenderArgs {
    /// A built-in scenario name (e.g. corridor_right) or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// Where to write the camera view (PNG).
    #[arg(long)]
    pub out: PathBuf,
    /// Platform TOML whose [camera] renders the view.
    #[arg(long, default_value = "config/turtlebot2.toml")]
    pub config: PathBuf,
    /// Also write the top-down map here (PNG).
    #[arg(long)]
    pub top_down: Option<PathBuf>,
    /// Map scale, pixels per metre.
    #[arg(long, default_value_t = 40.0)]
    pub px_per_m: f64,
    /// Put the robot here instead of the start (world x, metres).
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<f64>,
    /// Put the robot here instead of the start (world y, metres).
    #[arg(long, allow_hyphen_values = true)]
    pub y: Option<f64>,
    /// Robot heading instead of the start's, degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub yaw_deg: Option<f64>,
    /// Let the pedestrians walk this many seconds first.
    #[arg(long, default_value_t = 0.0)]
    pub time: f64,
    /// Render the camera view this many pixels wide (same lens and aspect ratio) instead of [camera] width.
    #[arg(long)]
    pub width: Option<u32>,
}
