//! The recording a replay writes (`--out`): the inputs it read, copied as
//! they were, and what the pipeline did with them — the twists, reference
//! paths, marked images and decisions — on the platform's topics, so the
//! new file replays and opens in Foxglove like the original.

use crate::pipeline::decisions::DecisionRecord;
use crate::pipeline::decisions::{DECISION_SCHEMA, DECISIONS_TOPIC};
use convoi_bag::{BagError, BagMessage, BagOptions, BagWriter};
use convoi_core::config::PlatformConfig;
use convoi_core::planner::Command;
use convoi_core::time::Stamp;
use convoi_ros::node::Qos;
use convoi_ros::{cdr, convert, msgs};
use std::collections::BTreeMap;
use std::path::Path;

/// The topics the replay writes its outputs on (absolute).
#[derive(Debug, Clone)]
pub struct OutputTopics {
    /// `geometry_msgs/Twist`.
    pub cmd_vel: String,
    /// `nav_msgs/Path`.
    pub path: String,
    /// `sensor_msgs/CompressedImage`.
    pub marked: String,
}

/// A replay's recording.
pub struct ReplayOutput {
    writer: BagWriter,
    topics: OutputTopics,
    odom_frame: String,
    first_error: Option<BagError>,
}

impl ReplayOutput {
    /// Creates `path`; `topics` from the platform.
    pub fn create(
        path: &Path,
        platform: &PlatformConfig,
        topics: OutputTopics,
    ) -> Result<Self, BagError> {
        Ok(Self {
            writer: BagWriter::create(path, BagOptions::default())?,
            topics,
            odom_frame: platform.ros.odom_frame.clone(),
            first_error: None,
        })
    }

    fn keep(&mut self, r: Result<(), BagError>) {
        if let Err(e) = r {
            self.first_error.get_or_insert(e);
        }
    }

    /// A metadata record.
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) {
        let r = self.writer.metadata(name, entries);
        self.keep(r);
    }

    /// An input as it was recorded (types convoi does not know are left out).
    pub fn input(&mut self, m: &BagMessage) {
        if m.encoding != "cdr" || convoi_bag::schema::ros2msg(&m.schema).is_none() {
            return;
        }
        let qos = if m.topic == "/tf_static" || m.topic.ends_with("goal_pose") {
            Qos::Latched
        } else {
            Qos::SensorData
        };
        let r = self
            .writer
            .ros_channel(&m.topic, &m.schema, qos)
            .and_then(|()| {
                self.writer
                    .write(&m.topic, m.log_time, m.publish_time, &m.data)
            });
        self.keep(r);
    }

    fn ros<M: msgs::RosMessage>(&mut self, topic: &str, qos: Qos, t: u64, msg: &M) {
        let r = match cdr::encode(msg) {
            Ok(bytes) => self
                .writer
                .ros_channel(topic, &M::type_name(), qos)
                .and_then(|()| self.writer.write(topic, t, t, &bytes)),
            Err(e) => Err(BagError::UnknownType(format!("{}: {e}", M::type_name()))),
        };
        self.keep(r);
    }

    /// The replayed twist at `t` (ns).
    pub fn twist(&mut self, t: u64, c: Command) {
        let topic = self.topics.cmd_vel.clone();
        self.ros(
            &topic,
            Qos::Reliable {
                depth: 10,
                max_blocking: std::time::Duration::from_millis(20),
            },
            t,
            &convert::twist(c),
        );
    }

    /// A new reference path (odom frame) at `t`.
    pub fn path(&mut self, t: u64, points: &[(f64, f64)]) {
        let topic = self.topics.path.clone();
        let msg = convert::path_msg(Stamp(t as i64), &self.odom_frame, points);
        self.ros(&topic, Qos::Latched, t, &msg);
    }

    /// A marked image (JPEG) at `t`.
    pub fn marked(&mut self, t: u64, jpeg: &[u8]) {
        let topic = self.topics.marked.clone();
        let msg = convert::compressed_jpeg(Stamp(t as i64), "camera", jpeg.to_vec());
        self.ros(&topic, Qos::SensorData, t, &msg);
    }

    /// A decision of the replayed pipeline.
    pub fn decision(&mut self, d: &DecisionRecord) {
        let t = d.log_time_ns();
        let r = serde_json::to_string(d)
            .map_err(|e| BagError::UnknownType(e.to_string()))
            .and_then(|json| {
                self.writer
                    .json_channel(DECISIONS_TOPIC, "convoi.Decision", DECISION_SCHEMA)
                    .and_then(|()| self.writer.write(DECISIONS_TOPIC, t, t, json.as_bytes()))
            });
        self.keep(r);
    }

    /// Finishes the file; the first write error, if any, is the error.
    pub fn finish(self) -> Result<std::path::PathBuf, BagError> {
        if let Some(e) = self.first_error {
            return Err(e);
        }
        self.writer.finish()
    }
}
