//! `convoi sim serve`'s simulator: a world served over DDS as a robot would
//! serve itself — lidar, odometry, `/tf`, goal and camera out, cmd_vel in —
//! in real time, on an integer sim clock.
//!
//! Step k is at k · [`STEP_NS`] exactly; a scan, an image and the goal are
//! due at the steps that are multiples of their periods, so no schedule
//! drifts and no "same time within ε" is needed. The world's own physics
//! ([`World::step`]) is stepped by the step in seconds. Messages are stamped
//! with ROS time (the clock given in [`ServeOptions::clock`]); the faults'
//! windows are in sim seconds.

use super::faults::{CameraMsg, SensorFaults};
pub use super::serve_report::{Ended, ServeReport};
use convoi_core::config::{ImageTransport, PlatformConfig, RosSection};
use convoi_core::planner::Command;
use convoi_core::time::Stamp;
use convoi_ros::convert;
use convoi_ros::msgs::{self, TfMessage};
use convoi_ros::node::{NodeConfig, NodeError, Publisher, Qos, RosNode, Subscription};
use convoi_sim::faults::{Fault, FaultKind, FaultPlan};
use convoi_sim::{Scenario, SimOptions, World};
use std::future::Future;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// The sim clock's step, nanoseconds (20 ms).
pub const STEP_NS: i64 = 20_000_000;
/// A scan every 100 ms.
const SCAN_EVERY: i64 = steps_in(100_000_000);
/// An image every 0.5 s.
const IMAGE_EVERY: i64 = steps_in(500_000_000);
/// The goal every 1 s.
const GOAL_EVERY: i64 = steps_in(1_000_000_000);
/// Standing at the goal longer than this (and still) ends `exit_at_goal`.
const AT_GOAL_HOLD_NS: i64 = 500_000_000;
/// A base driver stops when cmd_vel has not come for this long (wall clock).
const CMD_VEL_TIMEOUT: Duration = Duration::from_millis(500);

/// How many steps make `period_ns` (a compile error unless it is a whole
/// number of steps).
const fn steps_in(period_ns: i64) -> i64 {
    assert!(period_ns % STEP_NS == 0 && period_ns > 0);
    period_ns / STEP_NS
}

/// Whether something due every `every` steps is due at step `k`.
fn due(k: i64, every: i64) -> bool {
    k % every == 0
}

/// Why the simulator could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The camera cannot be rendered at that scale.
    #[error("--render-scale must be in (0, 1], not {0}")]
    RenderScale(f64),
    /// `[ros]` names interfaces that are not there.
    #[error("{0}")]
    Interfaces(String),
    /// The ROS domain, node or one of its topics.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The async runtime of the node.
    #[error("cannot start the async runtime")]
    Runtime(#[source] std::io::Error),
    /// A fault of what the robot runs (its VLM or CLIP), not of the robot.
    #[error(
        "fault {0}: sim serve is the robot, not its VLM or CLIP; inject it with convoi demo or eval"
    )]
    NotTheRobots(Fault),
    /// The report could not be written.
    #[error("cannot write {}", path.display())]
    Report {
        /// Where.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// How to serve.
#[derive(Debug, Clone, Copy)]
pub struct ServeOptions {
    /// Seed of the world's noise and of the faults.
    pub seed: u64,
    /// Stop after this many seconds of sim time.
    pub duration: f64,
    /// Stop once the robot is at the goal and standing still.
    pub exit_at_goal: bool,
    /// Render the camera at this fraction of the configured resolution, (0, 1].
    pub render_scale: f64,
    /// The ROS clock that stamps the messages (the robot's system clock).
    pub clock: fn() -> Stamp,
}

/// The faults the simulated robot injects into what it publishes: the
/// scenario's own and the extra ones, none of them a VLM or CLIP fault.
#[derive(Debug, Clone)]
pub struct RobotFaults(FaultPlan);

impl RobotFaults {
    /// The scenario's faults, then `extra`; a VLM or CLIP fault is refused.
    pub fn new(scenario: &Scenario, extra: &[Fault]) -> Result<Self, ServeError> {
        let plan = super::fault_plan(scenario, extra);
        if let Some(f) = plan
            .faults()
            .iter()
            .find(|f| f.kind.is_vlm() || f.kind == FaultKind::ClipFail)
        {
            return Err(ServeError::NotTheRobots(*f));
        }
        Ok(Self(plan))
    }

    /// The faults, in order.
    pub fn faults(&self) -> &[Fault] {
        self.0.faults()
    }
}

/// The topics the simulated robot publishes.
struct Publishers {
    scan: Publisher<msgs::LaserScan>,
    odom: Publisher<msgs::Odometry>,
    goal: Publisher<msgs::PoseStamped>,
    tf: Publisher<TfMessage>,
    raw: Option<Publisher<msgs::Image>>,
    jpeg: Option<Publisher<msgs::CompressedImage>>,
    /// Kept so that its latched mounts stay offered.
    _tf_static: Publisher<TfMessage>,
}

impl Publishers {
    fn new(node: &mut RosNode, ros: &RosSection) -> Result<Self, NodeError> {
        let scan = node.publisher(&ros.scan_topic, Qos::SensorData)?;
        let odom = node.publisher(
            &ros.odom_topic,
            Qos::Reliable {
                depth: 5,
                max_blocking: Duration::from_millis(5),
            },
        )?;
        let goal = node.publisher(&ros.goal_topic, Qos::Latched)?;
        let tf = node.publisher("/tf", Qos::SensorData)?;
        let tf_static = node.publisher("/tf_static", Qos::Latched)?;
        let raw = match ros.image_transport {
            ImageTransport::Raw => Some(node.publisher(&ros.image_topic, Qos::SensorData)?),
            _ => None,
        };
        let jpeg = match ros.image_transport {
            ImageTransport::Compressed => {
                Some(node.publisher(&ros.compressed_image_topic(), Qos::SensorData)?)
            }
            _ => None,
        };
        Ok(Self {
            scan,
            odom,
            goal,
            tf,
            raw,
            jpeg,
            _tf_static: tf_static,
        })
    }
}

/// The simulated robot on the ROS graph, ready to [`Server::serve`].
pub struct Server {
    publishers: Publishers,
    cmd_vel: Subscription<msgs::Twist>,
    stopped_by: Arc<OnceLock<&'static str>>,
    runtime: tokio::runtime::Runtime,
    _node: RosNode,
    world: World,
    scenario: Scenario,
    platform: PlatformConfig,
    options: ServeOptions,
    domain: u16,
}

impl Server {
    /// Builds the world of `scenario` for `platform` and joins the ROS graph
    /// with `[ros]`'s domain (or `ROS_DOMAIN_ID`), topics and interfaces as
    /// node `convoi_sim`; the mounts go out on `/tf_static` at once.
    pub fn start(
        scenario: Scenario,
        platform: PlatformConfig,
        options: ServeOptions,
    ) -> Result<Self, ServeError> {
        if !(options.render_scale > 0.0 && options.render_scale <= 1.0) {
            return Err(ServeError::RenderScale(options.render_scale));
        }
        let ros = &platform.ros;
        let mut world_platform = platform.clone();
        convoi_sim::scale_camera(&mut world_platform, options.render_scale);
        let world = World::new(
            scenario.clone(),
            &world_platform,
            SimOptions {
                seed: options.seed,
                ..SimOptions::default()
            },
        );
        let (domain, _) = convoi_ros::node::domain_from_env(ros.domain_id)?;
        let interfaces = ros.interface_addrs().map_err(ServeError::Interfaces)?;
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
            .map_err(ServeError::Runtime)?;
        let spinner = node.spinner()?;
        runtime.spawn(async move {
            let _ = spinner.spin().await;
        });
        let publishers = Publishers::new(&mut node, ros)?;
        let cmd_vel = node.subscribe::<msgs::Twist>(&ros.cmd_vel_topic, Qos::SensorData)?;
        let mounts = crate::pipeline::mounts::mount_transforms(&platform, (options.clock)());
        let _ = publishers._tf_static.publish(mounts);
        Ok(Self {
            publishers,
            cmd_vel,
            stopped_by: Arc::default(),
            runtime,
            _node: node,
            world,
            scenario,
            platform,
            options,
            domain,
        })
    }

    /// The ROS domain joined.
    pub fn domain(&self) -> u16 {
        self.domain
    }

    /// The runtime the node spins on (stop signals are installed on it).
    pub fn runtime(&self) -> &tokio::runtime::Handle {
        self.runtime.handle()
    }

    /// Ends serving (at the next step) when `stop` resolves, with its name
    /// as [`Ended::Signal`].
    pub fn stop_when(&self, stop: impl Future<Output = &'static str> + Send + 'static) {
        let by = self.stopped_by.clone();
        self.runtime.spawn(async move {
            let _ = by.set(stop.await);
        });
    }

    /// Serves in real time with `faults` until the duration runs out, the
    /// robot stands at the goal (with `exit_at_goal`) or a stop comes.
    pub fn serve(&mut self, faults: RobotFaults) -> ServeReport {
        let ros = self.platform.ros.clone();
        let mut sensors = SensorFaults::new(faults.0, ros.clone(), self.options.seed);
        let dt = Stamp(STEP_NS).as_secs_f64();
        let end = Stamp::from_secs_f64(self.options.duration);
        let goal = self.scenario.goal();
        let tolerance = self.platform.planner.goal_tolerance + 0.05;
        let mut command = (Command::default(), Instant::now());
        let mut trajectory = vec![(self.world.robot_pose().x, self.world.robot_pose().y)];
        let mut reached = false;
        let mut at_goal_since: Option<Stamp> = None;
        let start = Instant::now();
        let mut received = 0u64;
        let mut ended = Ended::Duration;
        let mut k: i64 = 0;
        let at = |k: i64| Stamp(k.saturating_mul(STEP_NS));
        while at(k) < end {
            if let Some(&signal) = self.stopped_by.get() {
                ended = Ended::Signal(signal);
                break;
            }
            let now = at(k);
            let t = now.as_secs_f64();
            let stamp = (self.options.clock)();
            while let Ok(Some((twist, _))) = self.cmd_vel.take() {
                command = (convert::command_from_twist(&twist), Instant::now());
                received += 1;
            }
            let c = if command.1.elapsed() < CMD_VEL_TIMEOUT {
                command.0
            } else {
                Command::default()
            };
            self.publish_sensors(&mut sensors, k, t, stamp, goal);
            self.world.step(c.v, c.w, dt);
            k += 1;
            let pose = self.world.robot_pose();
            trajectory.push((pose.x, pose.y));
            if (pose.x - goal.0).hypot(pose.y - goal.1) <= tolerance {
                reached = true;
                let since = *at_goal_since.get_or_insert(now);
                if self.options.exit_at_goal
                    && c.v.abs() < 1e-3
                    && now.0 - since.0 > AT_GOAL_HOLD_NS
                {
                    ended = Ended::Goal;
                    break;
                }
            }
            // Real time: the next step when its wall-clock time comes.
            let due = start + Duration::from_nanos(at(k).0.max(0) as u64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        ServeReport {
            scenario: self.scenario.name().to_string(),
            reached_goal: reached,
            ended,
            collisions: self.world.collisions(),
            duration_s: at(k).as_secs_f64(),
            twists_received: received,
            final_pose: self.world.robot_pose(),
            goal,
            trajectory,
        }
    }

    /// What the robot's drivers publish at step `k` (sim time `t`, ROS time
    /// `stamp`): odometry and `/tf` every step, the scan, the goal and the
    /// image when due.
    fn publish_sensors(
        &mut self,
        sensors: &mut SensorFaults,
        k: i64,
        t: f64,
        stamp: Stamp,
        goal: (f64, f64),
    ) {
        if due(k, SCAN_EVERY)
            && let Some(msg) = sensors.scan_msg(t, stamp, self.world.scan())
        {
            let _ = self.publishers.scan.publish(msg);
        }
        let p = &self.publishers;
        let odom = self.world.odometry();
        let odom = convoi_core::odometry::Odometry {
            pose: odom.pose,
            v: odom.v,
            w: odom.w,
        };
        let msg = sensors.odometry_msg(t, stamp, odom);
        let _ = p.tf.publish(convert::tf_from_odometry(&msg));
        let _ = p.odom.publish(msg);
        if due(k, GOAL_EVERY) {
            let _ = p.goal.publish(sensors.goal_now(t, stamp, goal));
        }
        if due(k, IMAGE_EVERY) && self.platform.ros.image_transport != ImageTransport::None {
            self.publish_image(sensors.camera_msg(t, stamp, self.world.render()), stamp);
        }
    }

    /// What the camera driver publishes: the frame raw or as a JPEG, or
    /// what a fault made of it.
    fn publish_image(&self, msg: CameraMsg, stamp: Stamp) {
        let (p, frame) = (&self.publishers, &self.platform.ros.camera_frame);
        match msg {
            CameraMsg::Nothing => {}
            CameraMsg::Frame(image) => {
                if let Some(raw) = &p.raw {
                    let _ = raw.publish(convert::image_to_msg(stamp, frame, &image));
                }
                if let Some(jpeg) = &p.jpeg
                    && let Ok(bytes) = convoi_core::marking::encode_jpeg(&image, 85)
                {
                    let _ = jpeg.publish(convert::compressed_jpeg(stamp, frame, bytes));
                }
            }
            CameraMsg::Compressed(corrupt) => {
                if let Some(jpeg) = &p.jpeg {
                    let _ = jpeg.publish(corrupt);
                }
                // A raw frame cut short: fewer bytes than its size says.
                if let Some(raw) = &p.raw {
                    let mut msg = convert::image_to_msg(stamp, frame, &self.world.render());
                    msg.data.truncate(msg.data.len() / 2);
                    let _ = raw.publish(msg);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schedule_is_whole_steps_from_step_zero() {
        assert_eq!((SCAN_EVERY, IMAGE_EVERY, GOAL_EVERY), (5, 25, 50));
        let over_one_second = |every| (0..=50).filter(|&k| due(k, every)).collect::<Vec<_>>();
        assert_eq!(
            over_one_second(SCAN_EVERY),
            (0..=50).step_by(5).collect::<Vec<_>>()
        );
        assert_eq!(over_one_second(IMAGE_EVERY), vec![0, 25, 50]);
        assert_eq!(over_one_second(GOAL_EVERY), vec![0, 50]);
        // Step k at k·dt exactly, even an hour in (a sum of 0.02 s drifts).
        let hour = 3600 * 1_000_000_000 / STEP_NS;
        assert_eq!(Stamp(hour * STEP_NS), Stamp::from_secs_f64(3600.0));
        assert!(due(hour, SCAN_EVERY) && due(hour, GOAL_EVERY));
    }

    #[test]
    fn a_vlm_or_clip_fault_is_refused_and_sensor_faults_are_kept() {
        let scenario = convoi_sim::builtin("corridor_right")
            .expect("a built-in scenario")
            .expect("it parses");
        let fault = |text: &str| text.parse::<Fault>().expect("a fault");
        let vlm = ["vlm_silent@1", "clip_fail@2-3"];
        for text in vlm {
            let err = RobotFaults::new(&scenario, &[fault(text)]).unwrap_err();
            assert!(
                err.to_string().starts_with("fault ")
                    && err
                        .to_string()
                        .contains("sim serve is the robot, not its VLM or CLIP"),
                "{err}"
            );
        }
        let kept = RobotFaults::new(&scenario, &[fault("lidar_dropout@1-2")]).expect("kept");
        assert_eq!(kept.faults().last(), Some(&fault("lidar_dropout@1-2")));
    }
}
