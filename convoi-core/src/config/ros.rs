//! `[ros]`: how the daemon meets the robot over ROS 2 (DDS) — topic names,
//! message type choices, frames, QoS and the network — and `[realtime]`:
//! how the control thread asks the kernel for real time.
//!
//! Defaults follow the ROS conventions (`scan`, `odom`, `goal_pose`,
//! `cmd_vel`, REP 105 frame names). Topic names are relative to
//! `ros.namespace` unless they start with `/`.

use serde::{Deserialize, Serialize};

use super::validate::{Checker, End::*};

/// `[ros]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RosSection {
    /// DDS domain; `ROS_DOMAIN_ID` in the environment takes precedence, as in ROS.
    pub domain_id: u16,
    /// The node's namespace (`/` or `/robot1`).
    pub namespace: String,
    /// The node's name.
    pub node_name: String,
    /// IPv4/IPv6 addresses of the interfaces DDS may use; empty: all.
    pub interfaces: Vec<String>,
    /// `sensor_msgs/LaserScan` input.
    pub scan_topic: String,
    /// `nav_msgs/Odometry` input.
    pub odom_topic: String,
    /// `geometry_msgs/PoseStamped` goal input (RViz's and Foxglove's goal tools).
    pub goal_topic: String,
    /// The camera: `raw` subscribes `sensor_msgs/Image` on `image_topic`,
    /// `compressed` `sensor_msgs/CompressedImage` on `image_topic` + `/compressed`,
    /// `none` runs without a camera (plain DWA).
    pub image_transport: ImageTransport,
    /// The camera's base topic (image_transport's convention).
    pub image_topic: String,
    /// Velocity command output.
    pub cmd_vel_topic: String,
    /// `twist` (`geometry_msgs/Twist`, what base drivers such as Kobuki's
    /// subscribe) or `twist_stamped` (`geometry_msgs/TwistStamped`).
    pub cmd_vel_type: CmdVelType,
    /// Milliseconds a reliable cmd_vel publish may wait for a full send
    /// window before the twist is dropped (on the publisher thread, never the
    /// control thread; the next twist supersedes it anyway).
    pub cmd_vel_max_blocking_ms: u64,
    /// `nav_msgs/Path` output: the reference path, odom frame.
    pub path_topic: String,
    /// `sensor_msgs/CompressedImage` output: the marked image of each query.
    pub marked_image_topic: String,
    /// `std_msgs/String` output: the context as JSON with its probabilities.
    pub context_topic: String,
    /// `std_msgs/String` output: mode, inputs, reasons, as JSON, once a second.
    pub status_topic: String,
    /// The odometry frame (REP 105): goals and paths are in it.
    pub odom_frame: String,
    /// The robot's body frame (REP 105).
    pub base_frame: String,
    /// The frame the scans are stamped with; other frames are dropped.
    /// Empty: the frame of the first scan, its mount `base_frame → frame`
    /// from `/tf_static` or `/tf` (the `[lidar]` mount when TF has none).
    pub lidar_frame: String,
    /// The frame the images are stamped with; other frames are dropped.
    /// Empty: as for `lidar_frame`, with the `[camera]` mount as fallback.
    pub camera_frame: String,
    /// Where the lidar and camera poses come from: `config` (`[lidar]`,
    /// `[camera]`) or `tf_static` (base_frame → lidar_frame / camera_frame on
    /// `/tf_static`, waited for at start-up; the camera frame x forward, z up).
    pub extrinsics: Extrinsics,
    /// Seconds to wait at start-up for `/tf_static` when `extrinsics = "tf_static"`.
    pub tf_static_timeout_s: f64,
    /// An image older than this (by its stamp) is not used for a query, seconds.
    pub image_max_age_s: f64,
    /// The transform tree's topics (`tf2_msgs/TFMessage`): `/tf` (reliable,
    /// volatile, depth 100, as tf2_ros) and `/tf_static` (transient local).
    pub tf_topic: String,
    /// See `tf_topic`.
    pub tf_static_topic: String,
    /// `nav2_msgs/SpeedLimit` input (Nav2's speed filter): caps the speed.
    pub speed_limit_topic: String,
    /// The `nav2_msgs/action/NavigateToPose` action server's name ("" for none).
    pub navigate_to_pose_action: String,
    /// The `nav2_msgs/action/FollowPath` action server's name ("" for none).
    pub follow_path_action: String,
    /// ROS time from `/clock` (`rosgraph_msgs/Clock`) instead of the system
    /// clock, for stamps, input ages and the query policy (Gazebo,
    /// `ros2 bag play --clock`); the control period stays on the monotonic
    /// clock, and no input is trusted before the first `/clock`.
    pub use_sim_time: bool,
    /// Publish cmd_vel every control period even without a goal (zero
    /// twists while idle), as convoi did before 0.2. By default cmd_vel is
    /// published only while a goal is in force, then three zero twists, so
    /// teleop and twist_mux can share the topic.
    pub publish_when_idle: bool,
}

impl Default for RosSection {
    fn default() -> Self {
        Self {
            domain_id: 0,
            namespace: "/".into(),
            node_name: "convoi".into(),
            interfaces: Vec::new(),
            scan_topic: "scan".into(),
            odom_topic: "odom".into(),
            goal_topic: "goal_pose".into(),
            image_transport: ImageTransport::Raw,
            image_topic: "camera/image_raw".into(),
            cmd_vel_topic: "cmd_vel".into(),
            cmd_vel_type: CmdVelType::Twist,
            cmd_vel_max_blocking_ms: 5,
            path_topic: "convoi/reference_path".into(),
            marked_image_topic: "convoi/marked_image/compressed".into(),
            context_topic: "convoi/context".into(),
            status_topic: "convoi/status".into(),
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
            lidar_frame: "laser".into(),
            camera_frame: "camera".into(),
            extrinsics: Extrinsics::Config,
            tf_static_timeout_s: 10.0,
            image_max_age_s: 1.0,
            tf_topic: "/tf".into(),
            tf_static_topic: "/tf_static".into(),
            speed_limit_topic: "speed_limit".into(),
            navigate_to_pose_action: "navigate_to_pose".into(),
            follow_path_action: "follow_path".into(),
            use_sim_time: false,
            publish_when_idle: false,
        }
    }
}

/// `ros.image_transport`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum ImageTransport {
    /// `sensor_msgs/Image` on `image_topic`.
    Raw,
    /// `sensor_msgs/CompressedImage` on `image_topic/compressed`.
    Compressed,
    /// No camera.
    None,
}

config_words!(ImageTransport {
    Raw => "raw",
    Compressed => "compressed",
    None => "none",
});

/// `ros.cmd_vel_type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum CmdVelType {
    /// `geometry_msgs/Twist`.
    Twist,
    /// `geometry_msgs/TwistStamped` (header: stamp of the step, base frame).
    TwistStamped,
}

config_words!(CmdVelType {
    Twist => "twist",
    TwistStamped => "twist_stamped",
});

/// `ros.extrinsics`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum Extrinsics {
    /// From `[lidar]` and `[camera]`.
    Config,
    /// From `/tf_static`.
    TfStatic,
}

config_words!(Extrinsics {
    Config => "config",
    TfStatic => "tf_static",
});

impl RosSection {
    /// `interfaces` as addresses (a validated section parses; the error names the entry).
    pub fn interface_addrs(&self) -> Result<Vec<std::net::IpAddr>, String> {
        self.interfaces
            .iter()
            .map(|a| {
                a.parse()
                    .map_err(|_| format!("ros.interfaces: {a:?} is not an IP address"))
            })
            .collect()
    }

    /// The compressed image topic (`image_topic` + `/compressed`).
    pub fn compressed_image_topic(&self) -> String {
        format!("{}/compressed", self.image_topic.trim_end_matches('/'))
    }
}

/// `[realtime]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RealtimeSection {
    /// SCHED_FIFO priority of the control thread, 1–99; 0 keeps the normal scheduler.
    pub priority: u8,
    /// Lock all memory (`mlockall`) so the control thread never page-faults.
    pub lock_memory: bool,
    /// CPUs the control thread may run on (empty: any).
    pub cpus: Vec<usize>,
    /// Refuse to start when SCHED_FIFO or the memory lock is not granted.
    pub required: bool,
    /// Seconds between status messages (the status topic and systemd's
    /// `STATUS=`). The watchdog's interval comes from systemd (`WATCHDOG_USEC`).
    pub status_interval_s: f64,
    /// Plan as soon as the period's first new scan lands, not at the
    /// period's end (still one step per period; the deadline steps when no
    /// scan came). `false`: a step at each deadline only, as Nav2's
    /// controller_server does.
    pub wake_on_scan: bool,
}

impl Default for RealtimeSection {
    fn default() -> Self {
        Self {
            priority: 80,
            lock_memory: true,
            cpus: Vec::new(),
            required: false,
            status_interval_s: 1.0,
            wake_on_scan: true,
        }
    }
}

/// Checks a topic name as ROS 2 does (the subset that matters: not empty,
/// letters, digits, `_` and `/`, no `//`, not starting with a digit).
fn check_topic(k: &mut Checker, key: &str, name: &str) {
    let body = name.strip_prefix('/').unwrap_or(name);
    let valid_chars = body
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/' || c == '~');
    if body.is_empty()
        || !valid_chars
        || body.contains("//")
        || body.ends_with('/')
        || body.starts_with(|c: char| c.is_ascii_digit())
    {
        k.problem(
            key,
            format!(
                "{name:?} is not a ROS topic name: letters, digits, `_` and `/`, \
                 not starting with a digit, no empty segment"
            ),
        );
    }
}

/// Checks `[ros]`.
pub(crate) fn check_ros(r: &RosSection, k: &mut Checker) {
    // DDS maps the domain to UDP ports 7400 + 250 · domain: above 232 they overflow.
    k.count("ros.domain_id", r.domain_id as usize, 0, 232);
    if r.namespace != "/" {
        check_topic(k, "ros.namespace", &r.namespace);
        if !r.namespace.starts_with('/') {
            k.problem("ros.namespace", "must start with `/`");
        }
    }
    if r.node_name.is_empty()
        || !r
            .node_name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
        || r.node_name.starts_with(|c: char| c.is_ascii_digit())
    {
        k.problem(
            "ros.node_name",
            format!(
                "{:?} is not a ROS node name: letters, digits and `_`, not starting with a digit",
                r.node_name
            ),
        );
    }
    for (i, a) in r.interfaces.iter().enumerate() {
        if a.parse::<std::net::IpAddr>().is_err() {
            k.problem(
                format!("ros.interfaces[{i}]"),
                format!(
                    "{a:?} is not an IP address (give the address of each interface DDS may use)"
                ),
            );
        }
    }
    for (key, name) in [
        ("ros.scan_topic", &r.scan_topic),
        ("ros.odom_topic", &r.odom_topic),
        ("ros.goal_topic", &r.goal_topic),
        ("ros.image_topic", &r.image_topic),
        ("ros.cmd_vel_topic", &r.cmd_vel_topic),
        ("ros.path_topic", &r.path_topic),
        ("ros.marked_image_topic", &r.marked_image_topic),
        ("ros.context_topic", &r.context_topic),
        ("ros.status_topic", &r.status_topic),
        ("ros.tf_topic", &r.tf_topic),
        ("ros.tf_static_topic", &r.tf_static_topic),
        ("ros.speed_limit_topic", &r.speed_limit_topic),
    ] {
        check_topic(k, key, name);
    }
    for (key, name) in [
        ("ros.navigate_to_pose_action", &r.navigate_to_pose_action),
        ("ros.follow_path_action", &r.follow_path_action),
    ] {
        if !name.is_empty() {
            check_topic(k, key, name);
        }
    }
    check_distinct_topics(r, k);
    for (key, name) in [
        ("ros.odom_frame", &r.odom_frame),
        ("ros.base_frame", &r.base_frame),
    ] {
        k.non_empty(key, name);
    }
    if r.odom_frame == r.base_frame {
        k.problem("ros.base_frame", "must differ from ros.odom_frame");
    }
    k.count(
        "ros.cmd_vel_max_blocking_ms",
        r.cmd_vel_max_blocking_ms as usize,
        0,
        100,
    );
    k.range(
        "ros.tf_static_timeout_s",
        r.tf_static_timeout_s,
        Excl(0.0),
        Incl(300.0),
    );
    k.range(
        "ros.image_max_age_s",
        r.image_max_age_s,
        Excl(0.0),
        Incl(60.0),
    );
}

/// `name` as the node resolves it: absolute as given, else under `namespace`.
fn resolved(namespace: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{}/{name}", namespace.trim_end_matches('/'))
    }
}

/// No two roles on one topic: with `odom_topic = cmd_vel_topic = "scan"` the
/// daemon would read its own twists as scans. Names are compared as the node
/// resolves them (`scan` and `/scan` are one topic in namespace `/`); the
/// camera counts with the topic its transport subscribes.
fn check_distinct_topics(r: &RosSection, k: &mut Checker) {
    let image = match r.image_transport {
        ImageTransport::Raw => Some(("ros.image_topic", r.image_topic.clone())),
        ImageTransport::Compressed => Some((
            "ros.image_topic (+ /compressed)",
            r.compressed_image_topic(),
        )),
        ImageTransport::None => None,
    };
    let roles: Vec<(&str, String)> = [
        ("ros.scan_topic", r.scan_topic.clone()),
        ("ros.odom_topic", r.odom_topic.clone()),
        ("ros.goal_topic", r.goal_topic.clone()),
    ]
    .into_iter()
    .chain(image)
    .chain([
        ("ros.cmd_vel_topic", r.cmd_vel_topic.clone()),
        ("ros.path_topic", r.path_topic.clone()),
        ("ros.marked_image_topic", r.marked_image_topic.clone()),
        ("ros.context_topic", r.context_topic.clone()),
        ("ros.status_topic", r.status_topic.clone()),
    ])
    .map(|(key, name)| (key, resolved(&r.namespace, &name)))
    .collect();
    for (i, (key, topic)) in roles.iter().enumerate() {
        if let Some((first, _)) = roles[..i].iter().find(|(_, t)| t == topic) {
            let shown: String = topic.chars().take(200).collect();
            k.problem(
                *key,
                format!("{shown:?} is also {first}: each role needs a topic of its own"),
            );
        }
    }
}

/// Checks `[realtime]`.
pub(crate) fn check_realtime(r: &RealtimeSection, k: &mut Checker) {
    k.count("realtime.priority", r.priority as usize, 0, 99);
    let cpus = std::thread::available_parallelism().map_or(1024, |n| n.get().max(1024));
    for (i, &c) in r.cpus.iter().enumerate() {
        k.count(&format!("realtime.cpus[{i}]"), c, 0, cpus - 1);
    }
    k.range(
        "realtime.status_interval_s",
        r.status_interval_s,
        Excl(0.0),
        Incl(60.0),
    );
}
