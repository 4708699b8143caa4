//! `convoi sim serve`: the built-in simulator as a ROS 2 robot. It publishes
//! the simulated lidar, odometry, camera, goal and `/tf` over DDS in real
//! time and drives its robot with the cmd_vel it receives — so `convoi run`
//! (or RViz, Foxglove, any ROS 2 node) can be tried without a robot.
//!
//! It ends at `--duration`, at the goal (`--exit-at-goal`) or on SIGTERM,
//! SIGINT, SIGHUP or SIGQUIT, and in each case prints its summary and
//! writes `--report`. With `--exit-at-goal` the exit code says whether the
//! robot stopped at the goal: 0 if it did, 1 if it did not.

use crate::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_core::config::{ImageTransport, PlatformConfig};
use convoi_core::planner::Command;
use convoi_daemon::robot::mounts::mount_transforms;
use convoi_daemon::robot::ros_now;
use convoi_daemon::robot::signals::StopSignals;
use convoi_daemon::simulation;
use convoi_daemon::simulation::faults::{CameraMsg, SensorFaults};
use convoi_ros::convert;
use convoi_ros::msgs::{self, TfMessage};
use convoi_ros::node::{NodeConfig, Qos, RosNode, domain_from_env};
use convoi_sim::{SimOptions, World};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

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
    if !(args.render_scale > 0.0 && args.render_scale <= 1.0) {
        return Err(anyhow!(
            "--render-scale must be in (0, 1], not {}",
            args.render_scale
        ));
    }
    let ros = platform.ros.clone();
    let mut world_platform = platform.clone();
    simulation::scale_camera(&mut world_platform, args.render_scale);
    let mut world = World::new(
        scenario.clone(),
        &world_platform,
        SimOptions {
            seed: args.seed,
            ..SimOptions::default()
        },
    );
    let (domain, _) = domain_from_env(ros.domain_id)?;
    let interfaces = ros.interface_addrs().map_err(|e| anyhow!(e))?;
    let mut node = RosNode::new(&NodeConfig {
        domain_id: domain,
        namespace: ros.namespace.clone(),
        name: "convoi_sim".into(),
        interfaces,
    })?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let spinner = node.spinner()?;
    runtime.spawn(async move {
        let _ = spinner.spin().await;
    });
    // A stop signal ends the loop; the summary and the report are written.
    let mut signals = StopSignals::install(runtime.handle()).context("signal handlers")?;
    let stopped_by: Arc<OnceLock<&'static str>> = Arc::default();
    let by = stopped_by.clone();
    runtime.spawn(async move {
        let _ = by.set(signals.recv().await);
    });
    let scan_pub = node.publisher::<msgs::LaserScan>(&ros.scan_topic, Qos::SensorData)?;
    let odom_pub = node.publisher::<msgs::Odometry>(
        &ros.odom_topic,
        Qos::Reliable {
            depth: 5,
            max_blocking: Duration::from_millis(5),
        },
    )?;
    let goal_pub = node.publisher::<msgs::PoseStamped>(&ros.goal_topic, Qos::Latched)?;
    let tf_pub = node.publisher::<TfMessage>("/tf", Qos::SensorData)?;
    let tf_static = node.publisher::<TfMessage>("/tf_static", Qos::Latched)?;
    let raw_pub = match ros.image_transport {
        ImageTransport::Raw => {
            Some(node.publisher::<msgs::Image>(&ros.image_topic, Qos::SensorData)?)
        }
        _ => None,
    };
    let jpeg_pub =
        match ros.image_transport {
            ImageTransport::Compressed => Some(node.publisher::<msgs::CompressedImage>(
                &ros.compressed_image_topic(),
                Qos::SensorData,
            )?),
            _ => None,
        };
    let cmd_sub = node.subscribe::<msgs::Twist>(&ros.cmd_vel_topic, Qos::SensorData)?;

    let stamp = ros_now();
    let _ = tf_static.publish(mount_transforms(&platform, stamp));
    println!(
        "convoi sim serve: scenario {} on ROS domain {domain}: publishing {}, {}, {}{}; driving from {}",
        scenario.name(),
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

    let plan = simulation::fault_plan(&scenario, &args.faults);
    if let Some(f) = plan
        .faults()
        .iter()
        .find(|f| f.kind.is_vlm() || f.kind == convoi_sim::faults::FaultKind::ClipFail)
    {
        return Err(anyhow!(
            "fault {f}: sim serve is the robot, not its VLM or CLIP; inject it with convoi demo or eval"
        ));
    }
    if !plan.is_empty() {
        let list: Vec<String> = plan.faults().iter().map(|f| f.to_string()).collect();
        println!(
            "convoi sim serve: faults injected on purpose: {}",
            list.join(", ")
        );
    }
    let mut sensors = SensorFaults::new(plan, ros.clone(), args.seed);
    let dt = 0.02;
    let goal = scenario.goal();
    let (mut next_scan, mut next_image, mut next_goal) = (0.0, 0.0, 0.0);
    let mut command = (Command::default(), Instant::now());
    let mut trajectory = vec![(world.robot_pose().x, world.robot_pose().y)];
    let mut reached = false;
    let mut at_goal_since: Option<f64> = None;
    let start = Instant::now();
    let mut received = 0u64;
    let mut ended = "--duration";
    while world.time() < args.duration {
        if let Some(signal) = stopped_by.get() {
            ended = signal;
            break;
        }
        let t = world.time();
        let stamp = ros_now();
        while let Ok(Some((twist, _))) = cmd_sub.take() {
            command = (convert::command_from_twist(&twist), Instant::now());
            received += 1;
        }
        // A base driver stops when cmd_vel stops coming.
        let c = if command.1.elapsed() < Duration::from_millis(500) {
            command.0
        } else {
            Command::default()
        };
        if t + 1e-9 >= next_scan {
            next_scan += 0.1;
            if let Some(msg) = sensors.scan_msg(t, stamp, world.scan()) {
                let _ = scan_pub.publish(msg);
            }
        }
        let odom = world.odometry();
        let odom = convoi_core::odometry::Odometry {
            pose: odom.pose,
            v: odom.v,
            w: odom.w,
        };
        let msg = sensors.odometry_msg(t, stamp, odom);
        let _ = tf_pub.publish(convert::tf_from_odometry(&msg));
        let _ = odom_pub.publish(msg);
        if t + 1e-9 >= next_goal {
            next_goal += 1.0;
            let _ = goal_pub.publish(sensors.goal_now(t, stamp, goal));
        }
        if t + 1e-9 >= next_image && ros.image_transport != ImageTransport::None {
            next_image += 0.5;
            match sensors.camera_msg(t, stamp, world.render()) {
                CameraMsg::Nothing => {}
                CameraMsg::Frame(image) => {
                    if let Some(p) = &raw_pub {
                        let _ = p.publish(convert::image_to_msg(stamp, &ros.camera_frame, &image));
                    }
                    if let Some(p) = &jpeg_pub
                        && let Ok(jpeg) = convoi_core::marking::encode_jpeg(&image, 85)
                    {
                        let _ = p.publish(convert::compressed_jpeg(stamp, &ros.camera_frame, jpeg));
                    }
                }
                CameraMsg::Compressed(corrupt) => {
                    if let Some(p) = &jpeg_pub {
                        let _ = p.publish(corrupt);
                    }
                    // A raw frame cut short: fewer bytes than its size says.
                    if let Some(p) = &raw_pub {
                        let mut msg =
                            convert::image_to_msg(stamp, &ros.camera_frame, &world.render());
                        msg.data.truncate(msg.data.len() / 2);
                        let _ = p.publish(msg);
                    }
                }
            }
        }
        world.step(c.v, c.w, dt);
        let pose = world.robot_pose();
        trajectory.push((pose.x, pose.y));
        if (pose.x - goal.0).hypot(pose.y - goal.1) <= platform.planner.goal_tolerance + 0.05 {
            reached = true;
            let since = *at_goal_since.get_or_insert(t);
            if args.exit_at_goal && c.v.abs() < 1e-3 && t - since > 0.5 {
                ended = "goal";
                break;
            }
        }
        // Real time: the next step when its wall-clock time comes.
        let due = start + Duration::from_secs_f64(world.time());
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let pose = world.robot_pose();
    println!(
        "convoi sim serve: {} after {:.1} s (ended by {ended}), {} collision(s), {} twists received, final pose ({:.2}, {:.2})",
        if reached {
            "goal reached"
        } else {
            "goal not reached"
        },
        world.time(),
        world.collisions(),
        received,
        pose.x,
        pose.y
    );
    if let Some(path) = &args.report {
        let json = serde_json::json!({
            "scenario": scenario.name(),
            "reached_goal": reached,
            "ended": ended,
            "collisions": world.collisions(),
            "duration_s": world.time(),
            "twists_received": received,
            "final_pose": [pose.x, pose.y, pose.yaw],
            "goal": [goal.0, goal.1],
            "trajectory": trajectory.iter().step_by(10).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.exit_at_goal && ended != "goal" {
        eprintln!("error: --exit-at-goal: the robot did not stop at the goal (ended by {ended})");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
