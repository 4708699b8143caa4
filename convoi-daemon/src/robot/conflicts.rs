//! Conflicting publishers, from DDS discovery: more than one writer on a
//! topic convoi reads (scan, odometry, goal, the camera it subscribes), or
//! any other participant's writer on the cmd_vel topic convoi drives (a
//! second `convoi run` on the domain, a teleop node left running). Looked at
//! once a second on the async runtime, never on the control thread; each
//! count is on the status (`conflicts`), and a change of a conflicting count
//! is logged, at most one line per topic per [`LOG_EVERY`].

use super::log_once::RateLimit;
use convoi_core::config::{ImageTransport, RosSection};
use convoi_ros::node::{Discovery, NodeError, RemoteWriter, RosNode};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use tokio::runtime::Handle;

/// How often discovery is looked at.
pub const CHECK_EVERY: Duration = Duration::from_secs(1);

/// At most one log line per topic per this while its count keeps changing.
pub const LOG_EVERY: Duration = Duration::from_secs(10);

/// How many writers a log line names.
const NAMED: usize = 4;

/// The writers discovery saw at its last look, for the status.
#[derive(Debug, Default)]
pub struct ConflictCounts {
    /// Writers on the scan topic.
    pub scan_publishers: AtomicU64,
    /// Writers on the odometry topic.
    pub odom_publishers: AtomicU64,
    /// Writers on the goal topic.
    pub goal_publishers: AtomicU64,
    /// Writers on the camera topic convoi subscribes.
    pub image_publishers: AtomicU64,
    /// Other participants' writers on convoi's cmd_vel topic.
    pub cmd_vel_other_writers: AtomicU64,
    /// Whether a camera topic is subscribed (else `image_publishers` is not shown).
    pub image_watched: AtomicBool,
}

impl ConflictCounts {
    /// The status's `conflicts` object.
    pub fn to_json(&self) -> serde_json::Value {
        let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
        let mut json = serde_json::json!({
            "scan_publishers": n(&self.scan_publishers),
            "odom_publishers": n(&self.odom_publishers),
            "goal_publishers": n(&self.goal_publishers),
            "cmd_vel_other_writers": n(&self.cmd_vel_other_writers),
        });
        if self.image_watched.load(Ordering::Relaxed) {
            json["image_publishers"] = n(&self.image_publishers).into();
        }
        json
    }
}

/// Which of [`ConflictCounts`] a topic's count goes to.
type Counter = fn(&ConflictCounts) -> &AtomicU64;

/// One topic watched: its count, and what was last logged of it.
pub struct Watched {
    /// The ROS topic (for the log).
    topic: String,
    /// The DDS topic.
    dds: String,
    /// The status key.
    key: &'static str,
    /// How many writers are fine: 1 on an input, 0 others on cmd_vel.
    allowed: usize,
    counter: Counter,
    last_logged: usize,
    limit: RateLimit,
}

/// A line to log: a conflict (warn) or its end (info).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Line {
    /// More writers than allowed.
    Conflict(String),
    /// Back to what is allowed.
    Cleared(String),
}

impl Watched {
    fn new(
        topic: String,
        dds: String,
        key: &'static str,
        allowed: usize,
        counter: Counter,
    ) -> Self {
        Self {
            topic,
            dds,
            key,
            allowed,
            counter,
            last_logged: allowed,
            limit: RateLimit::new(LOG_EVERY),
        }
    }

    /// Takes the writers seen now: updates the count, and returns the line
    /// to log when the count changed from what was last logged, and it or
    /// that was a conflict, and the rate limit lets a line through (a
    /// change held back is logged at a later look).
    pub fn update(&mut self, writers: &[RemoteWriter], counts: &ConflictCounts) -> Option<Line> {
        let n = writers.len();
        (self.counter)(counts).store(n as u64, Ordering::Relaxed);
        let conflict = n > self.allowed;
        if n == self.last_logged || !(conflict || self.last_logged > self.allowed) {
            return None;
        }
        self.limit.ready()?;
        self.last_logged = n;
        let key = self.key;
        let topic = &self.topic;
        if !conflict {
            return Some(Line::Cleared(if self.allowed == 0 {
                format!("no other writer on {topic} any more (conflicts.{key} = 0)")
            } else {
                format!("{n} publisher(s) on {topic} again (conflicts.{key} = {n})")
            }));
        }
        let mut named: Vec<String> = writers.iter().take(NAMED).map(|w| w.to_string()).collect();
        if n > NAMED {
            named.push(format!("and {} more", n - NAMED));
        }
        let named = named.join(", ");
        Some(Line::Conflict(if self.allowed == 0 {
            format!(
                "conflicting writers: {n} other writer(s) on {topic}, which convoi drives: {named}; \
                 the robot gets both their twists and convoi's (conflicts.{key} = {n} on the status)"
            )
        } else {
            format!(
                "conflicting publishers: {n} publishers on {topic}, which convoi reads as one input: \
                 {named}; their messages interleave (conflicts.{key} = {n} on the status)"
            )
        }))
    }
}

/// The topics of `ros` convoi reads (as subscribed: `ros.image_transport`
/// says which camera topic, if any) and its cmd_vel topic, as [`Watched`].
pub fn watched_topics(
    node: &RosNode,
    ros: &RosSection,
    counts: &ConflictCounts,
) -> Result<Vec<Watched>, NodeError> {
    let mut inputs: Vec<(String, &'static str, Counter)> = vec![
        (ros.scan_topic.clone(), "scan_publishers", |c| {
            &c.scan_publishers
        }),
        (ros.odom_topic.clone(), "odom_publishers", |c| {
            &c.odom_publishers
        }),
        (ros.goal_topic.clone(), "goal_publishers", |c| {
            &c.goal_publishers
        }),
    ];
    let camera = match ros.image_transport {
        ImageTransport::None => None,
        ImageTransport::Raw => Some(ros.image_topic.clone()),
        ImageTransport::Compressed => Some(ros.compressed_image_topic()),
    };
    counts
        .image_watched
        .store(camera.is_some(), Ordering::Relaxed);
    if let Some(camera) = camera {
        inputs.push((camera, "image_publishers", |c| &c.image_publishers));
    }
    let mut watched = Vec::with_capacity(inputs.len() + 1);
    for (topic, key, counter) in inputs {
        let dds = node.dds_topic_name(&topic)?;
        watched.push(Watched::new(node.resolve(&topic), dds, key, 1, counter));
    }
    watched.push(Watched::new(
        node.resolve(&ros.cmd_vel_topic),
        node.dds_topic_name(&ros.cmd_vel_topic)?,
        "cmd_vel_other_writers",
        0,
        |c| &c.cmd_vel_other_writers,
    ));
    Ok(watched)
}

/// Looks at discovery every [`CHECK_EVERY`] on a task of `rt` until the
/// task is aborted: counts into `counts`, lines into the log. (The task
/// holds the participant: the node adopts it.)
pub fn watch(
    rt: &Handle,
    discovery: Discovery,
    mut watched: Vec<Watched>,
    counts: Arc<super::inputs::InputCounters>,
) -> tokio::task::JoinHandle<()> {
    let topics: Vec<String> = watched.iter().map(|w| w.dds.clone()).collect();
    rt.spawn(async move {
        let mut tick = tokio::time::interval(CHECK_EVERY);
        loop {
            tick.tick().await;
            let writers = discovery.writers_on(&topics);
            for (w, seen) in watched.iter_mut().zip(&writers) {
                match w.update(seen, &counts.conflicts) {
                    Some(Line::Conflict(line)) => tracing::warn!(topic = %w.topic, "{line}"),
                    Some(Line::Cleared(line)) => tracing::info!(topic = %w.topic, "{line}"),
                    None => {}
                }
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn writer(i: u8) -> RemoteWriter {
        RemoteWriter {
            participant: format!("{i:024x}"),
            address: Some(([127, 0, 0, 1], 7400 + u16::from(i)).into()),
        }
    }

    #[test]
    fn a_second_publisher_is_counted_and_logged_once_per_change_within_the_rate_limit() {
        let counts = ConflictCounts::default();
        let mut odom = Watched::new(
            "/odom".into(),
            "rt/odom".into(),
            "odom_publishers",
            1,
            |c| &c.odom_publishers,
        );
        // None, then the driver: no line.
        assert_eq!(odom.update(&[], &counts), None);
        assert_eq!(odom.update(&[writer(1)], &counts), None);
        assert_eq!(counts.odom_publishers.load(Ordering::Relaxed), 1);
        // A second one: a line naming both, counted.
        let two = [writer(1), writer(2)];
        let Some(Line::Conflict(line)) = odom.update(&two, &counts) else {
            panic!("no conflict line");
        };
        assert!(
            line.contains("2 publishers on /odom") && line.contains("127.0.0.1:7402"),
            "{line}"
        );
        assert_eq!(counts.odom_publishers.load(Ordering::Relaxed), 2);
        assert_eq!(counts.to_json()["odom_publishers"], 2);
        // While it lasts, nothing more; gone within the rate limit: counted, the
        // line held back (it comes at a later look once the interval is over).
        for _ in 0..100 {
            assert_eq!(odom.update(&two, &counts), None);
        }
        assert_eq!(odom.update(&[writer(1)], &counts), None);
        assert_eq!(counts.odom_publishers.load(Ordering::Relaxed), 1);
        odom.limit = RateLimit::new(Duration::ZERO);
        assert!(matches!(
            odom.update(&[writer(1)], &counts),
            Some(Line::Cleared(l)) if l.contains("1 publisher(s) on /odom again")
        ));
        // Any other writer on cmd_vel is a conflict; at most NAMED are named.
        let mut cmd = Watched::new(
            "/cmd_vel".into(),
            "rt/cmd_vel".into(),
            "cmd_vel_other_writers",
            0,
            |c| &c.cmd_vel_other_writers,
        );
        let many: Vec<RemoteWriter> = (1..=6).map(writer).collect();
        let Some(Line::Conflict(line)) = cmd.update(&many, &counts) else {
            panic!("no conflict line");
        };
        assert!(
            line.contains("6 other writer(s) on /cmd_vel") && line.contains("and 2 more"),
            "{line}"
        );
        assert_eq!(counts.to_json()["cmd_vel_other_writers"], 6);
        assert!(counts.to_json().get("image_publishers").is_none());
    }
}
