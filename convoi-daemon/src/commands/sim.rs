//! `convoi sim render`: the camera view and the top-down map of a scenario,
//! for people writing scenarios and for the docs.

use super::config_file;
use anyhow::{Context, Result, bail};
use clap::Subcommand;
use convoi_core::frames::{Pose2, wrap_angle};
use convoi_sim::{SimOptions, World, resolve};
use std::path::PathBuf;
use std::process::ExitCode;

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
    /// Platform TOML whose [camera] renders the view (default: the scenario
    /// family's built-in platform, as `convoi demo` uses).
    #[arg(long)]
    pub config: Option<PathBuf>,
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

/// Runs `convoi sim …`; errors are printed by the caller.
pub fn run(args: &SimArgs) -> Result<ExitCode> {
    match &args.command {
        SimCommand::Render(a) => render(a),
        SimCommand::Serve(a) => crate::commands::sim_serve::run(a),
    }
}

fn render(args: &SimRenderArgs) -> Result<ExitCode> {
    let scenario = resolve(&args.scenario)
        .with_context(|| format!("cannot load scenario {}", args.scenario))?;
    let platform = match &args.config {
        Some(path) => config_file::load(path)?.platform,
        None => {
            convoi_daemon::simulation::platform_for(scenario.family())
                .map_err(|e| anyhow::anyhow!(e))?
                .1
        }
    };
    let name = scenario.name().to_string();
    let mut world = World::new(scenario, &platform, SimOptions::default());
    if args.x.is_some() || args.y.is_some() || args.yaw_deg.is_some() {
        let s = world.robot_pose();
        world.set_robot_pose(Pose2::new(
            args.x.unwrap_or(s.x),
            args.y.unwrap_or(s.y),
            args.yaw_deg.map_or(s.yaw, |d| wrap_angle(d.to_radians())),
        ));
    }
    if args.time > 0.0 {
        // Let the pedestrians walk; the robot stands still.
        let mut t = 0.0;
        while t < args.time {
            let dt = (args.time - t).min(0.1);
            world.step(0.0, 0.0, dt);
            t += dt;
        }
    }
    let mut camera = *world.camera();
    if let Some(w) = args.width {
        if !(16..=8192).contains(&w) {
            bail!("--width {w}: allowed 16 to 8192 pixels");
        }
        let k = camera.intrinsics;
        let h = ((k.height as f64 * w as f64 / k.width as f64).round() as u32).max(1);
        camera.intrinsics = k.scaled_to(w, h);
    }
    let started = std::time::Instant::now();
    let frame = world.render_with(&camera);
    let ms = started.elapsed().as_secs_f64() * 1e3;
    frame
        .save(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let p = world.robot_pose();
    println!(
        "{name}: camera view {}×{} from ({:.2}, {:.2}, {:.0}°) in {ms:.1} ms -> {}",
        frame.width(),
        frame.height(),
        p.x,
        p.y,
        p.yaw.to_degrees(),
        args.out.display()
    );
    if let Some(map_path) = &args.top_down {
        let map = world.render_top_down(args.px_per_m);
        map.save(map_path)
            .with_context(|| format!("cannot write {}", map_path.display()))?;
        println!(
            "{name}: top-down map {}×{} at {} px/m -> {}",
            map.width(),
            map.height(),
            args.px_per_m,
            map_path.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
