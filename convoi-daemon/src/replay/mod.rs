//! The third side of the robot-I/O seam: an MCAP recording played back
//! into the same pipeline code (slots, reference task, control step) as the
//! robot and the simulator, in lockstep with the recording's clock or paced
//! at a multiple of it.
//!
//! The inputs (scan, odometry, goal, camera) go into the slots with their
//! header stamps, in log-time order. With the recorded answers
//! ([`ReplayVlm::Recorded`], the default) the reference path is the
//! recorded one — the VLM's answers as they were: deterministic; otherwise
//! the reference task runs on the recorded images and its queries are
//! answered live or by the annotator, the replay waiting for each answer
//! and delivering it after the latency it took. The control step runs at
//! each recorded cmd_vel (or, in a bag without one, at the platform rate),
//! and its twist is compared with the recorded twist; the queries and
//! answers are compared with the recorded decisions.

mod answers;
mod differences;
mod output;

pub use answers::{AnnotatorAnswerer, AnnotatorWorld, ReplayVlm};
pub use differences::{QueryDifferences, compare};
pub use output::{OutputTopics, ReplayOutput};

use crate::pipeline::clip_perception::NoPerception;
use crate::pipeline::control::ControlLoop;
use crate::pipeline::decisions::{DECISIONS_TOPIC, DecisionRecord};
use crate::pipeline::driver::{Driver, Sink};
use crate::pipeline::ingest;
use crate::pipeline::perception::Perception;
use crate::pipeline::reference_task::{QueryRequest, ReferenceTask, TaskOptions};
use crate::pipeline::slots::InputSlots;
use convoi_bag::{Bag, BagMessage};
use convoi_core::config::{Catalogue, PlatformConfig};
use convoi_core::frames::Pose2;
use convoi_core::planner::Command;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use convoi_ros::{cdr, convert, msgs};
use std::time::{Duration, Instant};

/// The ground-truth topic of simulated recordings (the true pose).
pub const TRUTH_POSE_TOPIC: &str = "/sim/ground_truth/pose";

/// The topics a replay reads (absolute names).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTopics {
    /// `sensor_msgs/LaserScan`.
    pub scan: String,
    /// `nav_msgs/Odometry`.
    pub odom: String,
    /// `geometry_msgs/PoseStamped`.
    pub goal: String,
    /// `sensor_msgs/Image` (raw camera).
    pub image: String,
    /// `sensor_msgs/CompressedImage` (the camera through image_transport).
    pub compressed_image: String,
    /// The recorded `nav_msgs/Path` (convoi's reference path).
    pub path: String,
    /// The recorded `geometry_msgs/Twist`.
    pub cmd_vel: String,
    /// The marked image convoi published (`sensor_msgs/CompressedImage`).
    pub marked: String,
}

impl ReplayTopics {
    /// The platform's `[ros]` names, made absolute.
    pub fn from_platform(p: &PlatformConfig) -> Self {
        let abs = |t: &str| {
            if t.starts_with('/') {
                t.to_string()
            } else {
                format!("{}/{t}", p.ros.namespace.trim_end_matches('/'))
            }
        };
        Self {
            scan: abs(&p.ros.scan_topic),
            odom: abs(&p.ros.odom_topic),
            goal: abs(&p.ros.goal_topic),
            image: abs(&p.ros.image_topic),
            compressed_image: abs(&p.ros.compressed_image_topic()),
            path: abs(&p.ros.path_topic),
            cmd_vel: abs(&p.ros.cmd_vel_topic),
            marked: abs(&p.ros.marked_image_topic),
        }
    }

    /// Where the replay writes its outputs.
    pub fn outputs(&self) -> OutputTopics {
        OutputTopics {
            cmd_vel: self.cmd_vel.clone(),
            path: self.path.clone(),
            marked: self.marked.clone(),
        }
    }
}

/// How fast the recording plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// As fast as the machine goes (the pipeline's clock is the recording's).
    Lockstep,
    /// At this multiple of the recorded rate (1.0: as recorded).
    Speed(f64),
}

/// How a replay runs.
pub struct ReplayOptions {
    /// Who answers the queries.
    pub vlm: ReplayVlm,
    /// Context and paved check for the reference task: CLIP, or `None` —
    /// nothing live (the generic prompt, no extrapolation), the world's
    /// ground truth with the annotator.
    pub perception: Option<Box<dyn Perception>>,
    /// How fast.
    pub pace: Pace,
    /// Write what the pipeline did here.
    pub output: Option<ReplayOutput>,
}

/// What a replay did, and how it differs from the recording.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct ReplaySummary {
    /// `recorded`, `live` or `annotator`.
    pub vlm: String,
    /// Control steps run.
    pub steps: usize,
    /// Steps compared with a recorded twist.
    pub compared: usize,
    /// Steps whose twist equals the recorded one bit for bit.
    pub identical: usize,
    /// RMS difference of v over the compared steps, m/s.
    pub rms_v: f64,
    /// RMS difference of ω, rad/s.
    pub rms_w: f64,
    /// Largest |Δv| or |Δω|.
    pub max_diff: f64,
    /// Messages that did not decode or convert (with the first reason).
    pub skipped: usize,
    /// The first reason a message was skipped.
    pub first_skip: Option<String>,
    /// Reference paths the control step got (recorded, or from replayed answers).
    pub paths: usize,
    /// Camera images read.
    pub images: usize,
    /// Whether the bag has a camera (without one the replay is DWA-only).
    pub camera: bool,
    /// The queries and answers against the recorded decisions.
    pub queries: QueryDifferences,
    /// The replayed twists, with their step times (ns).
    #[serde(skip)]
    pub twists: Vec<(u64, Command)>,
}

/// Why a bag cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// No odometry: the control step cannot run.
    #[error(
        "{file} has no messages on {topic} (nav_msgs/msg/Odometry): a replay needs odometry; name the topic with --topic odom=TOPIC if it is elsewhere"
    )]
    NoOdometry {
        /// The bag.
        file: String,
        /// The topic looked for.
        topic: String,
    },
    /// No scans.
    #[error(
        "{file} has no messages on {topic} (sensor_msgs/msg/LaserScan): name it with --topic scan=TOPIC"
    )]
    NoScan {
        /// The bag.
        file: String,
        /// The topic looked for.
        topic: String,
    },
    /// The annotator needs the simulator's ground truth.
    #[error(
        "{file} has no {TRUTH_POSE_TOPIC}: --vlm annotator replays recordings of the simulator (convoi demo, convoi eval) only"
    )]
    NoGroundTruth {
        /// The bag.
        file: String,
    },
    /// The reference task cannot start.
    #[error("[camera]: {0}")]
    Camera(String),
}

fn decode<T: msgs::RosMessage>(m: &BagMessage) -> Result<T, String> {
    cdr::decode::<T>(&m.data, T::NAME)
        .map_err(|e| format!("{}: {e}", convoi_core::quoted::cut(&m.topic)))
}

fn secs(ns: u64) -> f64 {
    Stamp(ns as i64).as_secs_f64()
}

fn stamp(ns: u64) -> Stamp {
    Stamp(i64::try_from(ns).unwrap_or(i64::MAX))
}

/// What a replay keeps of the driver's reports: the paths counted and
/// written, the marked images and decisions written, the decisions kept to
/// compare with the recorded ones.
struct ReplaySink<'a> {
    summary: &'a mut ReplaySummary,
    out: Option<&'a mut ReplayOutput>,
    decisions: &'a mut Vec<serde_json::Value>,
}

impl Sink for ReplaySink<'_> {
    fn query(&mut self, now: Stamp, request: &QueryRequest) {
        if let Some(w) = self.out.as_deref_mut() {
            w.marked(now.0.max(0) as u64, &request.jpeg);
        }
    }

    fn decision(&mut self, record: &DecisionRecord) {
        if let Some(w) = self.out.as_deref_mut() {
            w.decision(record);
        }
        if let Ok(v) = serde_json::to_value(record) {
            self.decisions.push(v);
        }
    }

    fn path(&mut self, now: Stamp, points: &[(f64, f64)]) {
        self.summary.paths += 1;
        if let Some(w) = self.out.as_deref_mut() {
            w.path(now.0.max(0) as u64, points);
        }
    }
}

/// Replays `bag` through the pipeline of `platform` with `catalogue`'s behaviours.
pub fn replay(
    bag: &Bag,
    platform: &PlatformConfig,
    catalogue: &Catalogue,
    topics: &ReplayTopics,
    mut options: ReplayOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(ReplaySummary, Option<ReplayOutput>), ReplayError> {
    let file = bag.path.display().to_string();
    if bag.on(&topics.odom).next().is_none() {
        return Err(ReplayError::NoOdometry {
            file,
            topic: topics.odom.clone(),
        });
    }
    if bag.on(&topics.scan).next().is_none() {
        return Err(ReplayError::NoScan {
            file,
            topic: topics.scan.clone(),
        });
    }
    if matches!(options.vlm, ReplayVlm::Annotator(_)) && bag.on(TRUTH_POSE_TOPIC).next().is_none() {
        return Err(ReplayError::NoGroundTruth { file });
    }
    let camera =
        bag.on(&topics.image).next().is_some() || bag.on(&topics.compressed_image).next().is_some();
    let queries = !matches!(options.vlm, ReplayVlm::Recorded) && camera;
    let mut driver = if queries {
        let task = ReferenceTask::new(
            platform,
            catalogue,
            TaskOptions {
                image_max_age: platform.ros.image_max_age_s,
                no_cbp: platform.vlm.no_cbp,
                ..TaskOptions::default()
            },
        )
        .map_err(|e| ReplayError::Camera(e.to_string()))?;
        Some(Driver::new(task, options.vlm.deadline()))
    } else {
        None
    };
    let recorded_steps = bag.on(&topics.cmd_vel).next().is_some();
    // A simulated run's goals are points (its scenario's); a robot's are
    // poses unless its platform ignored their heading.
    let goal_yaw = if bag.on(TRUTH_POSE_TOPIC).next().is_some() || platform.goal.ignore_yaw {
        ingest::GoalYaw::Ignore
    } else {
        ingest::GoalYaw::Honour
    };
    let period = (1e9 / platform.planner.rate_hz) as u64;
    let slots = InputSlots::new(platform.robot.max_linear_velocity);
    let mut control = ControlLoop::new(platform);
    let mut summary = ReplaySummary {
        vlm: options.vlm.name().into(),
        camera,
        ..ReplaySummary::default()
    };
    let ros = &platform.ros;
    let skip = |summary: &mut ReplaySummary, why: String| {
        summary.skipped += 1;
        summary.first_skip.get_or_insert(why);
    };
    let (mut sum_v, mut sum_w) = (0.0, 0.0);
    let t0 = bag.messages.first().map_or(0, |m| m.log_time);
    let mut next_step = t0 + period;
    let mut replayed_decisions: Vec<serde_json::Value> = Vec::new();
    let wall = Instant::now();
    let mut out = options.output.take();
    let total = bag.messages.len();
    for (i, m) in bag.messages.iter().enumerate() {
        progress(i, total);
        if let Pace::Speed(x) = options.pace {
            let due = Duration::from_secs_f64(secs(m.log_time.saturating_sub(t0)) / x);
            if let Some(wait) = due.checked_sub(wall.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        // An answer reaches the task once its time has come: before this
        // message, or — at the same time — after that time's tick and before
        // its control step, as in the simulator.
        let step_now = recorded_steps && m.topic == topics.cmd_vel;
        let log_time = stamp(m.log_time);
        if let Some(d) = driver.as_mut() {
            let mut sink = ReplaySink {
                summary: &mut summary,
                out: out.as_mut(),
                decisions: &mut replayed_decisions,
            };
            let due = if step_now {
                log_time
            } else {
                Stamp(log_time.0.saturating_sub(1))
            };
            d.deliver(due, &slots, &mut sink);
            d.publish(log_time, &mut sink);
        }
        // Without recorded steps, step at the platform rate up to this message.
        while !recorded_steps && next_step <= m.log_time {
            if let Some(d) = driver.as_mut() {
                let mut sink = ReplaySink {
                    summary: &mut summary,
                    out: out.as_mut(),
                    decisions: &mut replayed_decisions,
                };
                d.deliver(stamp(next_step), &slots, &mut sink);
                d.publish(stamp(next_step), &mut sink);
            }
            let o = control.step(Stamp(next_step as i64), &slots);
            summary.steps += 1;
            summary.twists.push((next_step, o.command));
            if let Some(w) = out.as_mut() {
                w.twist(next_step, o.command);
            }
            next_step += period;
        }
        let is_input = [
            &topics.scan,
            &topics.odom,
            &topics.goal,
            &topics.image,
            &topics.compressed_image,
        ]
        .contains(&&m.topic)
            || m.topic == "/tf"
            || m.topic == "/tf_static"
            || m.topic.starts_with("/sim/");
        if is_input && let Some(w) = out.as_mut() {
            w.input(m);
        }
        let t = &m.topic;
        let mut image = false;
        let ingested = |r: Result<(), ingest::IngestError>| r.map_err(|e| e.message);
        let result: Result<(), String> = if *t == topics.scan {
            decode::<msgs::LaserScan>(m).and_then(|s| ingested(ingest::put_scan(&slots, ros, s)))
        } else if *t == topics.odom {
            decode::<msgs::Odometry>(m).and_then(|o| ingested(ingest::put_odom(&slots, ros, &o)))
        } else if *t == topics.goal {
            decode::<msgs::PoseStamped>(m)
                .and_then(|g| ingested(ingest::put_goal(&slots, ros, &g, goal_yaw).map(|_| ())))
        } else if *t == topics.image && driver.is_some() {
            image = true;
            decode::<msgs::Image>(m).and_then(|im| ingested(ingest::put_image(&slots, ros, &im)))
        } else if *t == topics.compressed_image && driver.is_some() {
            image = true;
            decode::<msgs::CompressedImage>(m)
                .and_then(|im| ingested(ingest::put_compressed_image(&slots, ros, &im)))
        } else if t == TRUTH_POSE_TOPIC {
            match &mut options.vlm {
                ReplayVlm::Annotator(w) => decode::<msgs::PoseStamped>(m).and_then(|p| {
                    let truth = convert::pose2(&p.pose, "pose").map_err(|e| e.to_string())?;
                    w.follow(secs(m.log_time), truth);
                    Ok(())
                }),
                _ => Ok(()),
            }
        } else if *t == topics.path && driver.is_none() {
            decode::<msgs::Path>(m).map(|p| {
                let points: Vec<(f64, f64)> = p
                    .poses
                    .iter()
                    .map(|ps| (ps.pose.position.x, ps.pose.position.y))
                    .collect();
                summary.paths += 1;
                if let Some(w) = out.as_mut() {
                    w.path(m.log_time, &points);
                }
                slots.put_reference(Some(ReferencePath {
                    points,
                    capture_pose: Pose2::default(),
                    context: String::new(),
                    extrapolated: 0,
                }));
            })
        } else if *t == topics.cmd_vel && recorded_steps {
            decode::<msgs::Twist>(m).map(|tw| {
                let recorded = convert::command_from_twist(&tw);
                let o = control.step(Stamp(m.log_time as i64), &slots);
                summary.steps += 1;
                summary.compared += 1;
                summary.twists.push((m.log_time, o.command));
                if let Some(w) = out.as_mut() {
                    w.twist(m.log_time, o.command);
                }
                let (dv, dw) = (o.command.v - recorded.v, o.command.w - recorded.w);
                if o.command.v.to_bits() == recorded.v.to_bits()
                    && o.command.w.to_bits() == recorded.w.to_bits()
                {
                    summary.identical += 1;
                }
                sum_v += dv * dv;
                sum_w += dw * dw;
                summary.max_diff = summary.max_diff.max(dv.abs()).max(dw.abs());
            })
        } else {
            Ok(())
        };
        match result {
            Err(why) => skip(&mut summary, why),
            Ok(()) if image => summary.images += 1,
            Ok(()) => {}
        }
        // The reference task ticks on the newest image, every TICK_PERIOD.
        if let Some(d) = driver.as_mut() {
            let mut sink = ReplaySink {
                summary: &mut summary,
                out: out.as_mut(),
                decisions: &mut replayed_decisions,
            };
            if image && d.tick_due(log_time) {
                let mut nothing = NoPerception;
                let live = options.vlm.is_live();
                match &mut options.vlm {
                    ReplayVlm::Annotator(w) => {
                        let w: &AnnotatorWorld = w;
                        let mut truth = w.perception();
                        let perception: &mut dyn Perception = match &mut options.perception {
                            Some(p) => p.as_mut(),
                            None => &mut truth,
                        };
                        d.tick(log_time, &slots, perception, &mut w.answerer(), &mut sink);
                    }
                    vlm => {
                        let perception: &mut dyn Perception = match &mut options.perception {
                            Some(p) => p.as_mut(),
                            None => &mut nothing,
                        };
                        d.tick(log_time, &slots, perception, vlm, &mut sink);
                    }
                }
                // In lockstep with the recording, a live answer is waited
                // for and delivered after the latency it had.
                if live {
                    d.wait_for_answer();
                }
            }
            d.publish(log_time, &mut sink);
        }
    }
    if summary.compared > 0 {
        summary.rms_v = (sum_v / summary.compared as f64).sqrt();
        summary.rms_w = (sum_w / summary.compared as f64).sqrt();
    }
    let recorded: Vec<serde_json::Value> = bag
        .on(DECISIONS_TOPIC)
        .filter_map(|m| serde_json::from_slice(&m.data).ok())
        .collect();
    summary.queries = compare(&recorded, &replayed_decisions);
    Ok((summary, out))
}
