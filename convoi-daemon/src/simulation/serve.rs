//! `convoi sim serve`'s simulator: a world served over DDS as a robot would
//! serve itself — lidar, odometry, `/tf`, goal and camera out, cmd_vel in —
//! in real time, on an integer sim clock.
//!
//! Step k is at k · [`STEP_NS`] exactly; a scan, an image and the goal are
//! due at the steps that are multiples of their periods, so no schedule
//! drifts and no "same time within ε" is needed. The world's own physics
//! ([`World::step`]) is stepped by the step in seconds. Messages are stamped
//! with ROS time: the clock given in [`ServeOptions::clock`], or with
//! [`ServeOptions::sim_time`] the sim clock itself (0 at step 0, published
//! on `/clock` every step, running at that factor of real time); the
//! faults' windows are in sim seconds.
//!
//! QoS as a ROS 2 robot's: `/tf` as tf2_ros's broadcaster ([`Qos::tf`]),
//! `/tf_static` and the goal latched (reliable, transient local, keep last
//! 1: tf2_ros's `StaticBroadcasterQoS`, RViz's goal tool), `/clock`
//! reliable keep last 1 ([`Qos::clock`]). The goal is sent once, when a
//! first reader has matched ([`GOAL_SETTLE`]), and again only when a goal
//! fault changes it: a later reader gets it from the writer's history if it
//! is transient local, and a goal someone else sends is never overridden.

use super::faults::{CameraMsg, SensorFaults};
pub use super::serve_map::{MAP_FRAME, MapJump, MapOffset, MapToOdom};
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
/// The goal is sent this long (wall clock) after its first reader matched,
/// so that the reader has matched the writer too (a volatile reader, as
/// `convoi run`'s, gets only what is sent after that).
const GOAL_SETTLE: Duration = Duration::from_millis(500);
/// Standing at the goal longer than this (and still) ends `exit_at_goal`.
const AT_GOAL_HOLD_NS: i64 = 500_000_000;
/// A base driver stops when cmd_vel has not come for this long (sim time:
/// wall-clock time divided by the `--sim-time` factor).
const CMD_VEL_TIMEOUT: Duration = Duration::from_millis(500);
/// The fastest and slowest `--sim-time` factors.
const SIM_TIME_RATES: (f64, f64) = (0.01, 100.0);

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
    /// The sim clock cannot run at that factor of real time.
    #[error("--sim-time must be in [0.01, 100], not {0}")]
    SimTimeRate(f64),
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

/// The frame the served goal is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum GoalFrame {
    /// The odometry frame of `[ros]` (the world's frame in the simulator).
    #[default]
    Odom,
    /// [`MAP_FRAME`]: the same place in the world, through map → odom.
    Map,
}

/// How to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Seed of the world's noise and of the faults.
    pub seed: u64,
    /// Stop after this many seconds of sim time.
    pub duration: f64,
    /// Stop once the robot is at the goal and standing still.
    pub exit_at_goal: bool,
    /// Render the camera at this fraction of the configured resolution, (0, 1].
    pub render_scale: f64,
    /// The ROS clock that stamps the messages (the robot's system clock)
    /// when there is no [`Self::sim_time`].
    pub clock: fn() -> Stamp,
    /// Sim time at this factor of real time: the messages stamped with the
    /// sim clock (0 at the start) and `/clock` published every step.
    pub sim_time: Option<f64>,
    /// No goal at all (a test sends its own).
    pub no_goal: bool,
    /// The frame the goal is given in.
    pub goal_frame: GoalFrame,
    /// map → odom on `/tf` every step, if any (needed by [`GoalFrame::Map`]).
    pub map: Option<MapToOdom>,
}

impl ServeOptions {
    /// Real time with the given clock, the goal in odom, no map frame.
    pub fn new(seed: u64, duration: f64, render_scale: f64, clock: fn() -> Stamp) -> Self {
        Self {
            seed,
            duration,
            exit_at_goal: false,
            render_scale,
            clock,
            sim_time: None,
            no_goal: false,
            goal_frame: GoalFrame::Odom,
            map: None,
        }
    }

    /// The factor of real time the sim clock runs at (1 without `sim_time`).
    fn rate(&self) -> f64 {
        self.sim_time.unwrap_or(1.0)
    }

    /// The stamp of sim time `now`: the sim clock itself, or the ROS clock.
    fn stamp(&self, now: Stamp) -> Stamp {
        match self.sim_time {
            Some(_) => now,
            None => (self.clock)(),
        }
    }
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
    goal: Option<Publisher<msgs::PoseStamped>>,
    tf: Publisher<TfMessage>,
    clock: Option<Publisher<msgs::Clock>>,
    raw: Option<Publisher<msgs::Image>>,
    jpeg: Option<Publisher<msgs::CompressedImage>>,
    /// Kept so that its latched mounts stay offered.
    _tf_static: Publisher<TfMessage>,
}

impl Publishers {
    fn new(
        node: &mut RosNode,
        ros: &RosSection,
        options: &ServeOptions,
    ) -> Result<Self, NodeError> {
        let scan = node.publisher(&ros.scan_topic, Qos::SensorData)?;
        let odom = node.publisher(
            &ros.odom_topic,
            Qos::Reliable {
                depth: 5,
                max_blocking: Duration::from_millis(5),
            },
        )?;
        let goal = match options.no_goal {
            true => None,
            false => Some(node.publisher(&ros.goal_topic, Qos::Latched)?),
        };
        let tf = node.publisher("/tf", Qos::tf())?;
        let clock = match options.sim_time {
            Some(_) => Some(node.publisher("/clock", Qos::clock())?),
            None => None,
        };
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
            clock,
            raw,
            jpeg,
            _tf_static: tf_static,
        })
    }
}

/// Whether the goal may be sent: [`GOAL_SETTLE`] after its first reader
/// matched, and from then on.
#[derive(Debug, Default)]
struct GoalGate {
    first_reader: Option<Instant>,
}

impl GoalGate {
    /// With `readers` matched at `now`.
    fn open(&mut self, readers: usize, now: Instant) -> bool {
        if readers > 0 && self.first_reader.is_none() {
            self.first_reader = Some(now);
        }
        self.first_reader
            .is_some_and(|first| now.duration_since(first) >= GOAL_SETTLE)
    }
}

/// The simulated robot on the ROS graph, ready to [`Server::serve`]. The
/// fields go in the order they are dropped in: the endpoints, then the node
/// (which ends its spinner), then the runtime the spinner ran on.
pub struct Server {
    publishers: Publishers,
    cmd_vel: Subscription<msgs::Twist>,
    stopped_by: Arc<OnceLock<&'static str>>,
    node: RosNode,
    runtime: tokio::runtime::Runtime,
    goal_gate: GoalGate,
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
        if let Some(rate) = options.sim_time
            && !(SIM_TIME_RATES.0..=SIM_TIME_RATES.1).contains(&rate)
        {
            return Err(ServeError::SimTimeRate(rate));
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
        node.spin_on(runtime.handle())?;
        let publishers = Publishers::new(&mut node, ros, &options)?;
        let cmd_vel = node.subscribe::<msgs::Twist>(&ros.cmd_vel_topic, Qos::SensorData)?;
        let mounts = crate::pipeline::mounts::mount_transforms(&platform, options.stamp(Stamp(0)));
        let _ = publishers._tf_static.publish(mounts);
        Ok(Self {
            publishers,
            cmd_vel,
            stopped_by: Arc::default(),
            runtime,
            node,
            goal_gate: GoalGate::default(),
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
        let rate = self.options.rate();
        let cmd_vel_timeout = CMD_VEL_TIMEOUT.div_f64(rate);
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
            let stamp = self.options.stamp(now);
            while let Ok(Some((twist, _))) = self.cmd_vel.take() {
                command = (convert::command_from_twist(&twist), Instant::now());
                received += 1;
            }
            let c = if command.1.elapsed() < cmd_vel_timeout {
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
            // Real time (times the rate): the next step when its wall-clock time comes.
            let due = start + Duration::from_nanos(at(k).0.max(0) as u64).div_f64(rate);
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
    /// `stamp`): `/clock`, odometry and `/tf` (odom → base, map → odom)
    /// every step, the scan, the goal (when it changed) and the image when due.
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
        if let Some(clock) = &p.clock {
            let _ = clock.publish(msgs::Clock {
                clock: convert::time(stamp),
            });
        }
        let odom = self.world.odometry();
        let odom = convoi_core::odometry::Odometry {
            pose: odom.pose,
            v: odom.v,
            w: odom.w,
        };
        let msg = sensors.odometry_msg(t, stamp, odom);
        let _ = p.tf.publish(convert::tf_from_odometry(&msg));
        let _ = p.odom.publish(msg);
        if let Some(map) = &self.options.map {
            let _ =
                p.tf.publish(map.tf(t, stamp, &self.platform.ros.odom_frame));
        }
        if let Some(goal_pub) = &p.goal
            && self
                .goal_gate
                .open(self.node.subscription_count(goal_pub), Instant::now())
            && let Some(msg) = sensors.goal_msg(t, stamp, goal)
        {
            let msg = match (self.options.goal_frame, &self.options.map) {
                (GoalFrame::Map, Some(map)) => map.goal_in_map(t, msg),
                _ => msg,
            };
            let pos = msg.pose.position;
            tracing::info!(
                "goal sent at {t:.2} s: ({:.3}, {:.3}) in {}, latched",
                pos.x,
                pos.y,
                msg.header.frame_id
            );
            let _ = goal_pub.publish(msg);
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
        assert_eq!((SCAN_EVERY, IMAGE_EVERY), (5, 25));
        let over_one_second = |every| (0..=50).filter(|&k| due(k, every)).collect::<Vec<_>>();
        assert_eq!(
            over_one_second(SCAN_EVERY),
            (0..=50).step_by(5).collect::<Vec<_>>()
        );
        assert_eq!(over_one_second(IMAGE_EVERY), vec![0, 25, 50]);

        // At half real time a step comes every 40 ms of wall clock.
        let half = ServeOptions {
            sim_time: Some(0.5),
            ..ServeOptions::new(1, 1.0, 0.5, || Stamp(7))
        };
        assert_eq!(
            Duration::from_nanos(STEP_NS as u64).div_f64(half.rate()),
            Duration::from_millis(40)
        );
        assert_eq!(half.stamp(Stamp(STEP_NS)), Stamp(STEP_NS));
        let wall = ServeOptions::new(1, 1.0, 0.5, || Stamp(7));
        assert_eq!((wall.rate(), wall.stamp(Stamp(STEP_NS))), (1.0, Stamp(7)));
        // Step k at k·dt exactly, even an hour in (a sum of 0.02 s drifts).
        let hour = 3600 * 1_000_000_000 / STEP_NS;
        assert_eq!(Stamp(hour * STEP_NS), Stamp::from_secs_f64(3600.0));
        assert!(due(hour, SCAN_EVERY) && due(hour, IMAGE_EVERY));
    }

    #[test]
    fn the_goal_waits_for_a_reader_and_then_settles() {
        let mut gate = GoalGate::default();
        let t0 = Instant::now();
        assert!(!gate.open(0, t0 + Duration::from_secs(10)));
        let first = t0 + Duration::from_secs(11);
        assert!(!gate.open(1, first));
        assert!(!gate.open(1, first + GOAL_SETTLE / 2));
        assert!(gate.open(1, first + GOAL_SETTLE));
        // Open for good: the reader may leave, later ones read the history.
        assert!(gate.open(0, first + GOAL_SETTLE * 3));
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
