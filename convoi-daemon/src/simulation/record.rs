//! A simulated run recorded in the same MCAP form as the robot's
//! (`convoi run --record`): the sensors and outputs on their ROS topics,
//! stamped with sim time, the robot's pose on `/tf` (odom → base_link) so
//! Foxglove's 3D panel can place the scan and the paths, and the
//! simulator's ground truth on topics of its own (`/sim/ground_truth/…`).

use crate::pipeline::decisions::DecisionRecord;
use convoi_bag::RecorderHandle;
use convoi_core::frames::Pose2;
use convoi_core::planner::Command;
use convoi_core::scan::LaserScan;
use convoi_core::time::Stamp;
use convoi_ros::convert;
use convoi_ros::msgs;
use convoi_ros::node::Qos;
use image::RgbImage;

/// The frames a simulated recording uses (REP 105, as `convoi sim serve`).
const ODOM: &str = "odom";
const BASE: &str = "base_link";
const LASER: &str = "laser";
const CAMERA: &str = "camera";
/// The world frame of the ground truth.
const WORLD: &str = "world";

/// Records one simulated run.
#[derive(Debug, Clone)]
pub struct SimRecorder {
    handle: RecorderHandle,
}

fn ns(stamp: Stamp) -> u64 {
    stamp.0.max(0) as u64
}

impl SimRecorder {
    /// The name of the metadata record of a simulated run (scenario, seed, method).
    pub const METADATA: &'static str = "convoi.simulation";

    /// Records through `handle`.
    pub fn new(handle: RecorderHandle) -> Self {
        Self { handle }
    }

    /// A scan, as the lidar sends it.
    pub fn scan(&self, t: Stamp, scan: &LaserScan) {
        self.handle.ros(
            "/scan",
            Qos::SensorData,
            ns(t),
            ns(t),
            convert::scan_to_msg(t, LASER, scan),
        );
    }

    /// Odometry (the message the pipeline read), `/tf` odom → base_link,
    /// and the true pose in the world.
    pub fn odometry(&self, t: Stamp, odom: msgs::Odometry, truth: Pose2) {
        let tf = convert::tf_from_odometry(&odom);
        self.handle
            .ros("/odom", Qos::SensorData, ns(t), ns(t), odom);
        self.handle.ros("/tf", Qos::SensorData, ns(t), ns(t), tf);
        self.handle.ros(
            "/sim/ground_truth/pose",
            Qos::SensorData,
            ns(t),
            ns(t),
            msgs::PoseStamped {
                header: convert::header(t, WORLD),
                pose: convert::pose3(truth),
            },
        );
    }

    /// Which simulated run this is ([`Self::METADATA`]): what a replay
    /// with the annotator needs to rebuild the world.
    pub fn simulation(
        &self,
        scenario: &str,
        seed: u64,
        method: super::Method,
        render_scale: f64,
        annotator_latency: Option<f64>,
    ) {
        let mut entries = std::collections::BTreeMap::from([
            ("scenario".to_string(), scenario.to_string()),
            ("seed".to_string(), seed.to_string()),
            ("method".to_string(), method.to_string()),
            ("render_scale".to_string(), render_scale.to_string()),
        ]);
        if let Some(l) = annotator_latency {
            entries.insert("annotator_latency_s".into(), l.to_string());
        }
        self.handle.metadata(Self::METADATA, entries);
    }

    /// Where the lidar and the camera sit (`/tf_static`, latched).
    pub fn mounts(&self, platform: &convoi_core::config::PlatformConfig) {
        let mut p = platform.clone();
        p.ros.base_frame = BASE.into();
        p.ros.lidar_frame = LASER.into();
        p.ros.camera_frame = CAMERA.into();
        self.handle.ros(
            "/tf_static",
            Qos::Latched,
            0,
            0,
            crate::pipeline::mounts::mount_transforms(&p, Stamp::ZERO),
        );
    }

    /// The goal (odom frame), as RViz's goal tool sends it.
    pub fn goal(&self, t: Stamp, goal: (f64, f64)) {
        self.handle.ros(
            "/goal_pose",
            Qos::Latched,
            ns(t),
            ns(t),
            msgs::PoseStamped {
                header: convert::header(t, ODOM),
                pose: convert::pose3(Pose2::new(goal.0, goal.1, 0.0)),
            },
        );
    }

    /// A camera frame (JPEG, as image_transport's compressed topic).
    pub fn image(&self, t: Stamp, image: &RgbImage) {
        if let Ok(jpeg) = convoi_core::marking::encode_jpeg(image, 85) {
            self.handle.ros(
                "/camera/image_raw/compressed",
                Qos::SensorData,
                ns(t),
                ns(t),
                convert::compressed_jpeg(t, CAMERA, jpeg),
            );
        }
    }

    /// The twist the control step commanded.
    pub fn twist(&self, t: Stamp, c: Command) {
        self.handle
            .ros("/cmd_vel", Qos::SensorData, ns(t), ns(t), convert::twist(c));
    }

    /// The marked image of a query.
    pub fn marked(&self, t: Stamp, jpeg: &[u8]) {
        self.handle.ros(
            "/convoi/marked_image/compressed",
            Qos::Latched,
            ns(t),
            ns(t),
            convert::compressed_jpeg(t, CAMERA, jpeg.to_vec()),
        );
    }

    /// The reference path (odom frame).
    pub fn path(&self, t: Stamp, points: &[(f64, f64)]) {
        self.handle.ros(
            "/convoi/reference_path",
            Qos::Latched,
            ns(t),
            ns(t),
            convert::path_msg(t, ODOM, points),
        );
    }

    /// The context the scenario's ground truth names here.
    pub fn true_context(&self, t: Stamp, context: &str) {
        self.handle.ros(
            "/sim/ground_truth/context",
            Qos::SensorData,
            ns(t),
            ns(t),
            convert::string_msg(context),
        );
    }

    /// One decision of the reference task.
    pub fn decision(&self, record: &DecisionRecord) {
        crate::pipeline::decisions::record_decision(&self.handle, record);
    }
}
