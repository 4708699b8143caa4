//! The third side of the robot-I/O seam: an MCAP recording played back
//! into the same pipeline code (slots, control step) as the robot and the
//! simulator, in lockstep with the recording's clock.
//!
//! The inputs (scan, odometry, goal) go into the slots with their header
//! stamps, in log-time order; the reference path is the recorded one (the
//! VLM's answers as they were: deterministic); the control step runs at each
//! recorded cmd_vel (or, in a bag without one, at the platform rate), and its
//! twist is compared with the recorded twist.

use crate::pipeline::control::ControlLoop;
use crate::pipeline::slots::InputSlots;
use crate::robot::ros_inputs;
use convoi_bag::{Bag, BagMessage};
use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_core::planner::Command;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use convoi_ros::{cdr, convert, msgs};

/// The topics a replay reads (absolute names).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTopics {
    /// `sensor_msgs/LaserScan`.
    pub scan: String,
    /// `nav_msgs/Odometry`.
    pub odom: String,
    /// `geometry_msgs/PoseStamped`.
    pub goal: String,
    /// The recorded `nav_msgs/Path` (convoi's reference path).
    pub path: String,
    /// The recorded `geometry_msgs/Twist`.
    pub cmd_vel: String,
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
            path: abs(&p.ros.path_topic),
            cmd_vel: abs(&p.ros.cmd_vel_topic),
        }
    }
}

/// What a replay did, and how it differs from the recording.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct ReplaySummary {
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
    /// Reference paths taken from the recording.
    pub paths: usize,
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
}

fn decode<T: msgs::RosMessage>(m: &BagMessage) -> Result<T, String> {
    cdr::decode::<T>(&m.data, T::NAME).map_err(|e| format!("{}: {e}", m.topic))
}

/// Replays `bag` through the control step of `platform`.
pub fn replay(
    bag: &Bag,
    platform: &PlatformConfig,
    topics: &ReplayTopics,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ReplaySummary, ReplayError> {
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
    let recorded_steps = bag.on(&topics.cmd_vel).next().is_some();
    let period = (1e9 / platform.planner.rate_hz) as u64;
    let slots = InputSlots::default();
    let mut control = ControlLoop::new(platform);
    let mut summary = ReplaySummary::default();
    let ros = &platform.ros;
    let skip = |summary: &mut ReplaySummary, why: String| {
        summary.skipped += 1;
        summary.first_skip.get_or_insert(why);
    };
    let (mut sum_v, mut sum_w) = (0.0, 0.0);
    let mut next_step = bag.messages.first().map_or(0, |m| m.log_time) + period;
    let total = bag.messages.len();
    for (i, m) in bag.messages.iter().enumerate() {
        progress(i, total);
        // Without recorded steps, step at the platform rate up to this message.
        while !recorded_steps && next_step <= m.log_time {
            let out = control.step(Stamp(next_step as i64), &slots);
            summary.steps += 1;
            summary.twists.push((next_step, out.command));
            next_step += period;
        }
        let t = &m.topic;
        let result: Result<(), String> = if *t == topics.scan {
            decode::<msgs::LaserScan>(m).and_then(|s| ros_inputs::put_scan(&slots, ros, s))
        } else if *t == topics.odom {
            decode::<msgs::Odometry>(m).and_then(|o| ros_inputs::put_odom(&slots, ros, &o))
        } else if *t == topics.goal {
            decode::<msgs::PoseStamped>(m)
                .and_then(|g| ros_inputs::put_goal(&slots, ros, &g).map(|_| ()))
        } else if *t == topics.path {
            decode::<msgs::Path>(m).map(|p| {
                let points = p
                    .poses
                    .iter()
                    .map(|ps| (ps.pose.position.x, ps.pose.position.y))
                    .collect();
                summary.paths += 1;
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
                let out = control.step(Stamp(m.log_time as i64), &slots);
                summary.steps += 1;
                summary.compared += 1;
                summary.twists.push((m.log_time, out.command));
                let (dv, dw) = (out.command.v - recorded.v, out.command.w - recorded.w);
                if out.command.v.to_bits() == recorded.v.to_bits()
                    && out.command.w.to_bits() == recorded.w.to_bits()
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
        if let Err(why) = result {
            skip(&mut summary, why);
        }
    }
    if summary.compared > 0 {
        summary.rms_v = (sum_v / summary.compared as f64).sqrt();
        summary.rms_w = (sum_w / summary.compared as f64).sqrt();
    }
    Ok(summary)
}
