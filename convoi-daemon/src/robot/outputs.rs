//! What the daemon publishes: cmd_vel from the control thread's mailbox (on
//! a thread of its own, so a reliable publish that waits for a full send
//! window never touches the control thread), and the reference path, the
//! marked image, the context, the status and `/diagnostics`.

use crate::pipeline::histogram::Histogram;
use crate::pipeline::mailbox::MailboxReader;
use crate::pipeline::realtime::StepOutput;
use crate::robot::panic_stop;
use arc_swap::ArcSwapOption;
use convoi_bag::RecorderHandle;
use convoi_core::config::{CmdVelType, RosSection};
use convoi_core::planner::Command;
use convoi_core::time::Stamp;
use convoi_ros::convert;
use convoi_ros::msgs;
use convoi_ros::node::{NodeError, Publisher, Qos, RosNode};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Zero twists published after a goal ends (reached, canceled, aborted),
/// before cmd_vel is left to others.
pub const IDLE_ZEROS: u32 = 3;

/// The cmd_vel publisher's counters.
#[derive(Debug, Default)]
pub struct CmdVelStats {
    /// Twists published.
    pub published: AtomicU64,
    /// Publishes that failed (send window full past the blocking time).
    pub failed: AtomicU64,
    /// Control steps not published: no goal in force (cmd_vel left to others).
    pub idle: AtomicU64,
    /// Scan arrival (slot) → twist publish, ns.
    pub latency: Histogram,
    /// The newest step output published.
    pub last: ArcSwapOption<StepOutput>,
}

enum CmdVel {
    Twist(Publisher<msgs::Twist>),
    Stamped(Publisher<msgs::TwistStamped>, String),
}

impl CmdVel {
    fn record(&self, r: &RecorderHandle, topic: &str, qos: Qos, t: u64, stamp: Stamp, c: Command) {
        match self {
            CmdVel::Twist(_) => r.ros(topic, qos, t, t, convert::twist(c)),
            CmdVel::Stamped(_, frame) => {
                r.ros(topic, qos, t, t, convert::twist_stamped(stamp, frame, c))
            }
        }
    }

    fn publish(&self, stamp: Stamp, c: Command) -> bool {
        match self {
            CmdVel::Twist(p) => p.publish(convert::twist(c)).is_ok(),
            CmdVel::Stamped(p, frame) => p.publish(convert::twist_stamped(stamp, frame, c)).is_ok(),
        }
    }
}

/// The thread that publishes each new twist from the mailbox.
pub struct CmdVelThread {
    handle: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
}

impl CmdVelThread {
    /// Advertises cmd_vel (reliable, bounded blocking) and starts the thread.
    /// The control thread's mailbox writer must then wake the returned
    /// thread. However the thread ends (stopped, a panic in it, or a panic
    /// anywhere once [`panic_stop::install`] woke it), it publishes a zero
    /// twist three times.
    pub fn start(
        node: &mut RosNode,
        ros: &RosSection,
        mut mailbox: MailboxReader<StepOutput>,
        stats: Arc<CmdVelStats>,
        recorder: Option<RecorderHandle>,
        on_first_plan: impl FnOnce() + Send + 'static,
    ) -> Result<(Self, std::thread::Thread), NodeError> {
        let topic = node.resolve(&ros.cmd_vel_topic);
        let qos = Qos::Reliable {
            depth: 1,
            max_blocking: Duration::from_millis(ros.cmd_vel_max_blocking_ms),
        };
        let publisher = match ros.cmd_vel_type {
            CmdVelType::Twist => CmdVel::Twist(node.publisher(&ros.cmd_vel_topic, qos)?),
            CmdVelType::TwistStamped => CmdVel::Stamped(
                node.publisher(&ros.cmd_vel_topic, qos)?,
                ros.base_frame.clone(),
            ),
        };
        let publish_when_idle = ros.publish_when_idle;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("convoi-cmd-vel".into())
            .spawn(move || {
                let mut first = Some(on_first_plan);
                let mut trailing_zeros = 0u32;
                let mut last_stamp = Stamp::ZERO;
                let mut last_scan = None;
                // A panic here still ends in the zero twists below; a panic
                // elsewhere (the hook sets `panicked` and wakes this thread)
                // ends the loop.
                let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    while !flag.load(Ordering::Relaxed) && !panic_stop::panicked() {
                        panic_stop::inject("cmd_vel");
                        let Some(out) = mailbox.wait(Duration::from_millis(100)).copied() else {
                            continue;
                        };
                        // Ready once a step saw fresh inputs (planned, or no goal yet).
                        use crate::pipeline::control::ControlStatus::{NoGoal, Planned};
                        if matches!(out.output.status, Planned(_) | NoGoal)
                            && let Some(f) = first.take()
                        {
                            f();
                        }
                        // cmd_vel is convoi's only while a goal is in force
                        // (then a few zero twists): teleop and twist_mux can
                        // share it. With ros.publish_when_idle, every period.
                        if out.output.goal.is_some() || publish_when_idle {
                            trailing_zeros = IDLE_ZEROS;
                        } else if trailing_zeros > 0 {
                            trailing_zeros -= 1;
                        } else {
                            stats.idle.fetch_add(1, Ordering::Relaxed);
                            stats.last.store(Some(Arc::new(out)));
                            continue;
                        }
                        let ok = publisher.publish(out.stamp, out.output.command);
                        last_stamp = out.stamp;
                        if let Some(r) = &recorder {
                            let t = super::ros_now().0.max(0) as u64;
                            publisher.record(r, &topic, qos, t, out.stamp, out.output.command);
                        }
                        if ok {
                            stats.published.fetch_add(1, Ordering::Relaxed);
                        } else {
                            stats.failed.fetch_add(1, Ordering::Relaxed);
                        }
                        // Latency from a scan's arrival to the first twist planned on it.
                        if let Some(t) = out.scan_received
                            && last_scan != Some(t)
                        {
                            last_scan = Some(t);
                            stats.latency.record(t.elapsed().as_nanos() as u64);
                        }
                        stats.last.store(Some(Arc::new(out)));
                    }
                }));
                // Stopping: the robot is left standing.
                for _ in 0..3 {
                    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        publisher.publish(last_stamp, Command::default())
                    }));
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
            .map_err(|e| NodeError::Node {
                name: "convoi-cmd-vel thread".into(),
                message: e.to_string(),
            })?;
        let thread = handle.thread().clone();
        panic_stop::wake_on_panic(thread.clone());
        Ok((
            Self {
                handle: Some(handle),
                stop,
            },
            thread,
        ))
    }

    /// Publishes zero velocity and ends the thread.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

impl Drop for CmdVelThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// The QoS of the context, status and diagnostics: reliable, so that RViz's and Foxglove's default
/// subscriptions match. RustDDS lets a reliable writer have as many samples
/// unacknowledged as its depth: with depth 1 the sample after a reader
/// matched waited 5 ms for that reader's first acknowledgement and was
/// dropped (`Write timed out (reliable send window full)`, about 3 s after
/// start in 5 of 7 runs, as a Fast DDS reader of the status matched). Ten
/// lets a reader take its time to match.
const OUTPUT_QOS: Qos = Qos::Reliable {
    depth: 10,
    max_blocking: Duration::from_millis(5),
};

/// The QoS of the reference path and the marked image: reliable and
/// transient-local (latched), so that a viewer that comes later — RViz,
/// foxglove_bridge, the live view — gets the newest at once, and volatile
/// subscriptions match too. Each output's QoS, in [`Outputs::topics`] order.
const QOS: [Qos; 5] = [
    Qos::Latched,
    Qos::Latched,
    OUTPUT_QOS,
    OUTPUT_QOS,
    OUTPUT_QOS,
];

/// `/diagnostics`, as diagnostic_updater names it (absolute: one topic for
/// every node of the robot, whatever its namespace).
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";

/// The publishers of what the pipeline decided, for people to watch.
pub struct Outputs {
    recorder: Option<RecorderHandle>,
    topics: [String; 5],
    path: Publisher<msgs::Path>,
    marked: Publisher<msgs::CompressedImage>,
    context: Publisher<msgs::StringMsg>,
    status: Publisher<msgs::StringMsg>,
    diagnostics: Publisher<msgs::DiagnosticArray>,
    odom_frame: String,
    camera_frame: String,
}

impl Outputs {
    /// Advertises the path and marked image (latched), the context and
    /// status topics and `/diagnostics` (reliable, so that RViz's and Foxglove's default
    /// subscriptions match).
    pub fn advertise(
        node: &mut RosNode,
        ros: &RosSection,
        recorder: Option<RecorderHandle>,
    ) -> Result<Self, NodeError> {
        Ok(Self {
            recorder,
            topics: [
                node.resolve(&ros.path_topic),
                node.resolve(&ros.marked_image_topic),
                node.resolve(&ros.context_topic),
                node.resolve(&ros.status_topic),
                DIAGNOSTICS_TOPIC.to_string(),
            ],
            path: node.publisher(&ros.path_topic, QOS[0])?,
            marked: node.publisher(&ros.marked_image_topic, QOS[1])?,
            context: node.publisher(&ros.context_topic, QOS[2])?,
            status: node.publisher(&ros.status_topic, QOS[3])?,
            diagnostics: node.publisher(DIAGNOSTICS_TOPIC, QOS[4])?,
            odom_frame: ros.odom_frame.clone(),
            camera_frame: ros.camera_frame.clone(),
        })
    }

    /// Records `msg` on output `i` (as published, with its QoS).
    fn record<M: msgs::RosMessage + Clone + Send>(&self, i: usize, stamp: Stamp, msg: &M) {
        if let Some(r) = &self.recorder {
            let t = super::ros_now().0.max(0) as u64;
            r.ros(
                &self.topics[i],
                QOS[i],
                t,
                stamp.0.max(0) as u64,
                msg.clone(),
            );
        }
    }

    /// The reference path (odom frame).
    pub fn path(&self, stamp: Stamp, points: &[(f64, f64)]) {
        let msg = convert::path_msg(stamp, &self.odom_frame, points);
        self.record(0, stamp, &msg);
        let _ = self.path.publish(msg);
    }

    /// The marked image of a query (JPEG).
    pub fn marked_image(&self, stamp: Stamp, jpeg: Vec<u8>) {
        let msg = convert::compressed_jpeg(stamp, &self.camera_frame, jpeg);
        self.record(1, stamp, &msg);
        let _ = self.marked.publish(msg);
    }

    /// The context as JSON.
    pub fn context(&self, stamp: Stamp, json: String) {
        let msg = convert::string_msg(json);
        self.record(2, stamp, &msg);
        let _ = self.context.publish(msg);
    }

    /// The status as JSON.
    pub fn status(&self, stamp: Stamp, json: String) {
        let msg = convert::string_msg(json);
        self.record(3, stamp, &msg);
        let _ = self.status.publish(msg);
    }

    /// The parts' statuses on `/diagnostics`, stamped `stamp`.
    pub fn diagnostics(&self, stamp: Stamp, status: Vec<msgs::DiagnosticStatus>) {
        let msg = msgs::DiagnosticArray {
            header: convert::header(stamp, ""),
            status,
        };
        self.record(4, stamp, &msg);
        let _ = self.diagnostics.publish(msg);
    }
}
