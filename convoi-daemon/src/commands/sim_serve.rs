//! `convoi sim serve`: the built-in simulator as a ROS 2 robot. It publishes
//! the simulated lidar, odometry, camera, goal and `/tf` over DDS in real
//! time and drives its robot with the cmd_vel it receives — so `convoi run`
//! (or RViz, Foxglove, any ROS 2 node) can be tried without a robot.
//!
//! As a robot with a localiser it can also publish map → odom on `/tf`
//! (`--map-offset`, `--map-jump`, the goal in map with `--goal-frame map`);
//! as a simulator, `/clock` with every stamp in sim time (`--sim-time`);
//! `--no-goal` leaves the goal to whoever tests it.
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
use convoi_daemon::simulation::serve::{
    Ended, GoalFrame, MapJump, MapOffset, MapToOdom, RobotFaults, ServeOptions, Server,
};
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
    /// Publish no goal at all (a test or an action client sends its own;
    /// `--exit-at-goal` and the report still mean the scenario's goal).
    #[arg(long, conflicts_with = "goal_frame")]
    pub no_goal: bool,
    /// The frame the goal is published in: `odom`, or `map` (the same
    /// place in the world through map → odom, published then even without
    /// `--map-offset`). Sent once, latched, and again only when a goal
    /// fault changes it.
    #[arg(long, value_enum)]
    pub goal_frame: Option<GoalFrame>,
    /// Publish map → odom on `/tf` every step (as AMCL or a SLAM node
    /// does), odom at X,Y,YAW in map (metres, radians).
    #[arg(long, value_name = "X,Y,YAW", allow_hyphen_values = true)]
    pub map_offset: Option<MapOffset>,
    /// A localisation correction: map → odom jumps by DX,DY,DYAW at sim
    /// time T and stays so (repeatable; implies map → odom, from 0,0,0
    /// without `--map-offset`). The world does not move.
    #[arg(
        long = "map-jump",
        value_name = "DX,DY,DYAW@T",
        allow_hyphen_values = true
    )]
    pub map_jumps: Vec<MapJump>,
    /// Simulated time at RATE times real time (0.5: half speed): every
    /// stamp is sim time from 0, and `/clock` is published every step (for
    /// nodes with `use_sim_time`).
    #[arg(long, value_name = "RATE")]
    pub sim_time: Option<f64>,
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
    let goal_frame = args.goal_frame.unwrap_or_default();
    let map =
        (args.map_offset.is_some() || !args.map_jumps.is_empty() || goal_frame == GoalFrame::Map)
            .then(|| {
                let offset = args.map_offset.map(|o| o.0).unwrap_or_default();
                MapToOdom::new(offset, args.map_jumps.clone())
            });
    let options = ServeOptions {
        exit_at_goal: args.exit_at_goal,
        sim_time: args.sim_time,
        no_goal: args.no_goal,
        goal_frame,
        map: map.clone(),
        ..ServeOptions::new(args.seed, args.duration, args.render_scale, ros_now)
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
        if args.no_goal {
            "no goal (--no-goal)".to_string()
        } else {
            format!(
                "{} in {}",
                ros.goal_topic,
                match goal_frame {
                    GoalFrame::Odom => ros.odom_frame.as_str(),
                    GoalFrame::Map => "map",
                }
            )
        },
        match ros.image_transport {
            ImageTransport::Raw => format!(", {}", ros.image_topic),
            ImageTransport::Compressed => format!(", {}", ros.compressed_image_topic()),
            ImageTransport::None => String::new(),
        },
        ros.cmd_vel_topic
    );
    if let Some(map) = &map {
        let o = map.at(0.0);
        let jumps: Vec<String> = map.jumps().iter().map(|j| j.to_string()).collect();
        println!(
            "convoi sim serve: map -> {} on /tf at ({}, {}, {} rad){}",
            ros.odom_frame,
            o.x,
            o.y,
            o.yaw,
            if jumps.is_empty() {
                String::new()
            } else {
                format!(", jumps injected on purpose: {}", jumps.join(", "))
            }
        );
    }
    if let Some(rate) = args.sim_time {
        println!("convoi sim serve: sim time from 0 at {rate} x real time, on /clock");
    }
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
