//! `convoi sim serve`: the built-in simulator as a ROS 2 robot. It publishes
//! the simulated lidar, odometry, camera, goal and `/tf` over DDS in real
//! time and drives its robot with the cmd_vel it receives — so `convoi run`
//! (or RViz, Foxglove, any ROS 2 node) can be tried without a robot.
//!
//! It ends at `--duration`, at the goal (`--exit-at-goal`) or on SIGTERM,
//! SIGINT, SIGHUP or SIGQUIT, and in each case prints its summary and
//! writes `--report`. With `--exit-at-goal` the exit code says whether the
//! robot stopped at the goal: 0 if it did, 1 if it did not.

use super::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_core::config::{ImageTransport, PlatformConfig};
use convoi_daemon::robot::ros_now;
use convoi_daemon::robot::signals::StopSignals;
use convoi_daemon::simulation;
use convoi_daemon::simulation::serve::{Ended, RobotFaults, ServeOptions, Server};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi sim serve`.
#[derive(Debug, clap::Args)]
pub struct SimServeArgs {
    /// Built-in scenario name or a scenario file.
    #[arg(long, default_value = convoi_daemon::simulation::scenarios::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Platform TOML: robot, sensors and `[ros]` topics (default: the
    /// scenario family's built-in platform). Use the same file as `convoi run`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of the world's noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds of simulation.
    #[arg(long, default_value_t = 300.0)]
    pub duration: f64,
    /// Stop once the robot is at the goal and standing still; exit 1 when
    /// it ends otherwise (`--duration` ran out, or a signal came first).
    #[arg(long)]
    pub exit_at_goal: bool,
    /// Write the outcome (goal reached, collisions, time, path) as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Render the camera at this fraction of the configured resolution.
    #[arg(long, default_value_t = 0.5)]
    pub render_scale: f64,
    /// Inject a fault into what the simulated robot publishes:
    /// KIND[=VALUE]@START[-END] in sim seconds (repeatable; the sensor, goal
    /// and camera kinds of docs/faults.md). Added to the scenario's own `faults`.
    #[arg(long = "fault", value_name = "KIND[=VALUE]@START[-END]")]
    pub faults: Vec<convoi_sim::faults::Fault>,
}

/// Runs the simulator as a ROS 2 robot.
pub fn run(args: &SimServeArgs) -> Result<ExitCode> {
    let scenario = convoi_daemon::simulation::scenarios::find_scenario(&args.scenario)?;
    let platform: PlatformConfig = match &args.config {
        Some(path) => config_file::load(path)?.platform,
        None => {
            simulation::platform_for(scenario.family())
                .map_err(|e| anyhow!(e))?
                .1
        }
    };
    let ros = platform.ros.clone();
    let options = ServeOptions {
        seed: args.seed,
        duration: args.duration,
        exit_at_goal: args.exit_at_goal,
        render_scale: args.render_scale,
        clock: ros_now,
    };
    let mut server = Server::start(scenario.clone(), platform, options)?;
    // A stop signal ends the loop; the summary and the report are written.
    let mut signals = StopSignals::install(server.runtime()).context("signal handlers")?;
    server.stop_when(async move { signals.recv().await });
    println!(
        "convoi sim serve: scenario {} on ROS domain {}: publishing {}, {}, {}{}; driving from {}",
        scenario.name(),
        server.domain(),
        ros.scan_topic,
        ros.odom_topic,
        ros.goal_topic,
        match ros.image_transport {
            ImageTransport::Raw => format!(", {}", ros.image_topic),
            ImageTransport::Compressed => format!(", {}", ros.compressed_image_topic()),
            ImageTransport::None => String::new(),
        },
        ros.cmd_vel_topic
    );
    let faults = RobotFaults::new(&scenario, &args.faults)?;
    if !faults.faults().is_empty() {
        let list: Vec<String> = faults.faults().iter().map(|f| f.to_string()).collect();
        println!(
            "convoi sim serve: faults injected on purpose: {}",
            list.join(", ")
        );
    }
    let report = server.serve(faults);
    let pose = report.final_pose;
    println!(
        "convoi sim serve: {} after {:.1} s (ended by {}), {} collision(s), {} twists received, final pose ({:.2}, {:.2})",
        if report.reached_goal {
            "goal reached"
        } else {
            "goal not reached"
        },
        report.duration_s,
        report.ended.as_str(),
        report.collisions,
        report.twists_received,
        pose.x,
        pose.y
    );
    if let Some(path) = &args.report {
        report.write(path)?;
    }
    if args.exit_at_goal && report.ended != Ended::Goal {
        eprintln!(
            "error: --exit-at-goal: the robot did not stop at the goal (ended by {})",
            report.ended.as_str()
        );
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
