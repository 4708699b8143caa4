//! DDS subscriptions → the pipeline's input slots: scan, odometry, goal and
//! the camera (raw or compressed, decoded off the control thread, a frame
//! dropped rather than queued while the previous one decodes). Every
//! message is converted by `convoi_ros::convert`; one in an unexpected frame,
//! or otherwise unusable, is logged once per kind and counted, never guessed.

use super::log_once::{LogOnce, RateLimit};
use crate::pipeline::ingest::{IngestError, IngestErrorKind};
use crate::pipeline::slots::InputSlots;
use convoi_bag::RecorderHandle;
use convoi_core::config::{ImageTransport, RosSection};
use convoi_ros::convert;
use convoi_ros::msgs::{self, RosMessage};
use convoi_ros::node::{NodeError, Qos, RosNode, Subscription};
use futures::StreamExt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use tokio::runtime::Handle;

/// Messages received and dropped per input (for the status topic).
#[derive(Debug, Default)]
pub struct InputCounters {
    /// Scans put into the slot.
    pub scans: AtomicU64,
    /// Odometry messages put into the slot.
    pub odoms: AtomicU64,
    /// Goals accepted.
    pub goals: AtomicU64,
    /// Images put into the slot.
    pub images: AtomicU64,
    /// Messages dropped (wrong frame, bad fields, undecodable, busy decoder).
    pub dropped: AtomicU64,
    /// Writers on the inputs' topics and other writers on cmd_vel, from DDS discovery.
    pub conflicts: super::conflicts::ConflictCounts,
}

/// What of the inputs is recorded.
#[derive(Clone, Copy)]
pub struct InputRecording<'a> {
    /// The recorder (`None`: nothing is).
    pub recorder: Option<&'a RecorderHandle>,
    /// Whether camera images are (they are large).
    pub images: bool,
    /// Whether camera images go on to the pipeline (decoded into its slot:
    /// CoNVOI); `false`: they are only recorded (plain DWA plans on none).
    pub pipeline_images: bool,
}

/// Where the goal topic's goals go.
#[derive(Debug, Clone)]
pub struct TopicGoals {
    /// The goal task.
    pub handle: super::goals::GoalTaskHandle,
    /// Whether a goal's heading is turned to (not `goal.ignore_yaw`).
    pub honour_yaw: bool,
    /// The platform's top speed, which a percentage speed limit scales.
    pub max_linear_velocity: f64,
}

/// Where an input is recorded.
#[derive(Clone)]
struct Recording {
    handle: RecorderHandle,
    topic: String,
    qos: Qos,
}

/// Subscribes the inputs `[ros]` names and feeds `slots` from tasks on `rt`;
/// with `recorder`, every message is also recorded as received.
pub fn subscribe_inputs(
    node: &mut RosNode,
    ros: &RosSection,
    slots: Arc<InputSlots>,
    counters: Arc<InputCounters>,
    rt: &Handle,
    recording: InputRecording<'_>,
    goals: TopicGoals,
) -> Result<(), NodeError> {
    let InputRecording {
        recorder,
        images: record_images,
        pipeline_images,
    } = recording;
    // Recorded with the QoS convoi reads them with; the goal as latched, as
    // the goal tools offer it (a late viewer of the recording or the live
    // view gets it).
    let rec_as = |node: &RosNode, topic: &str, qos: Qos| {
        recorder.map(|h| Recording {
            handle: h.clone(),
            topic: node.resolve(topic),
            qos,
        })
    };
    let rec = |node: &RosNode, topic: &str| rec_as(node, topic, Qos::SensorData);
    let scan = node.subscribe::<msgs::LaserScan>(&ros.scan_topic, Qos::SensorData)?;
    let section = ros.clone();
    node.adopt(pump(
        rt,
        scan,
        "scan",
        counters.clone(),
        rec(node, &ros.scan_topic),
        {
            let (slots, counters) = (slots.clone(), counters.clone());
            let clock = super::clock::StampCheck::default();
            move |msg| {
                if let Ok(stamp) = convert::stamp(&msg.header) {
                    clock.check("scan", stamp);
                }
                crate::pipeline::ingest::put_scan(&slots, &section, msg)?;
                counters.scans.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
        },
    ));

    let odom = node.subscribe::<msgs::Odometry>(&ros.odom_topic, Qos::SensorData)?;
    let section = ros.clone();
    node.adopt(pump(
        rt,
        odom,
        "odom",
        counters.clone(),
        rec(node, &ros.odom_topic),
        {
            let (slots, counters) = (slots.clone(), counters.clone());
            // The odometry's transform on /tf, so a viewer of the recording
            // (or the live view) can place the scan and the paths.
            let tf = recorder.cloned();
            let clock = super::clock::StampCheck::default();
            move |msg| {
                if let Ok(stamp) = convert::stamp(&msg.header) {
                    clock.check("odometry", stamp);
                }
                crate::pipeline::ingest::put_odom(&slots, &section, &msg)?;
                if let Some(h) = &tf {
                    let t = crate::robot::ros_now().0.max(0) as u64;
                    let stamp =
                        convoi_ros::convert::stamp(&msg.header).map_or(t, |s| s.0.max(0) as u64);
                    h.ros(
                        "/tf",
                        Qos::SensorData,
                        t,
                        stamp,
                        convoi_ros::convert::tf_from_odometry(&msg),
                    );
                }
                counters.odoms.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
        },
    ));

    // Goals: RViz and Foxglove publish reliable (Foxglove also transient-local);
    // a best-effort reader matches both. Each goal goes to the goal task, in
    // its own frame (the same goal again, from a publisher that repeats it,
    // is not a new goal there).
    let goal = node.subscribe::<msgs::PoseStamped>(&ros.goal_topic, Qos::SensorData)?;
    node.adopt(pump(
        rt,
        goal,
        "goal",
        counters.clone(),
        rec_as(node, &ros.goal_topic, Qos::Latched),
        {
            let counters = counters.clone();
            let goals = goals.clone();
            move |msg| {
                let request = super::goals::topic_goal(&msg, goals.honour_yaw)?;
                let sent = goals.handle.send(super::goals::GoalCommand::Start {
                    request,
                    reply: None,
                    ended: None,
                });
                if !sent {
                    return Err(IngestError::new(
                        IngestErrorKind::Busy,
                        "the goal task is busy with earlier goals",
                    ));
                }
                counters.goals.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
        },
    ));

    // Nav2's speed filter publishes reliable, volatile, depth 10, on change only.
    let speed = node.subscribe::<msgs::SpeedLimit>(
        &ros.speed_limit_topic,
        Qos::Reliable {
            depth: 10,
            max_blocking: std::time::Duration::ZERO,
        },
    )?;
    node.adopt(pump(
        rt,
        speed,
        "speed_limit",
        counters.clone(),
        rec(node, &ros.speed_limit_topic),
        {
            let slots = slots.clone();
            let v_max = goals.max_linear_velocity;
            move |msg| {
                let limit = convoi_core::goal::SpeedLimit {
                    percentage: msg.percentage,
                    limit: msg.speed_limit,
                };
                let cap = limit
                    .cap(v_max)
                    .map_err(|e| IngestError::new(IngestErrorKind::NotFinite, e.to_string()))?;
                if slots.speed_cap() != cap {
                    match cap {
                        Some(c) => tracing::info!(
                            "speed limit {c:.2} m/s (speed_limit {}{})",
                            msg.speed_limit,
                            if msg.percentage { " %" } else { " m/s" }
                        ),
                        None => tracing::info!("speed limit lifted (the platform's {v_max} m/s)"),
                    }
                }
                slots.put_speed_cap(cap);
                Ok(())
            }
        },
    ));

    match ros.image_transport {
        ImageTransport::None => {}
        ImageTransport::Raw => {
            let sub = node.subscribe::<msgs::Image>(&ros.image_topic, Qos::SensorData)?;
            node.adopt(pump(
                rt,
                sub,
                "image",
                counters.clone(),
                rec(node, &ros.image_topic).filter(|_| record_images),
                {
                    let (slots, counters, section) = (slots.clone(), counters.clone(), ros.clone());
                    move |msg| {
                        if !pipeline_images {
                            return Ok(());
                        }
                        crate::pipeline::ingest::put_image(&slots, &section, &msg)?;
                        counters.images.fetch_add(1, Ordering::Relaxed);
                        Ok(())
                    }
                },
            ));
        }
        ImageTransport::Compressed => {
            let sub = node.subscribe::<msgs::CompressedImage>(
                &ros.compressed_image_topic(),
                Qos::SensorData,
            )?;
            let busy = Arc::new(AtomicBool::new(false));
            let handle = rt.clone();
            node.adopt(pump(
                rt,
                sub,
                "image",
                counters.clone(),
                rec(node, &ros.compressed_image_topic()).filter(|_| record_images),
                {
                    let (slots, counters, section) =
                        (slots.clone(), counters.clone(), Arc::new(ros.clone()));
                    // A flood of frames that do not decode: one line a second.
                    let image_log = Arc::new(RateLimit::new(std::time::Duration::from_secs(1)));
                    move |msg| {
                        if !pipeline_images {
                            return Ok(());
                        }
                        // A wrong frame is refused at once, before decoding.
                        convert::expect_frame(
                            "header.frame_id",
                            &msg.header.frame_id,
                            &section.camera_frame,
                        )?;
                        if busy.swap(true, Ordering::AcqRel) {
                            return Err(IngestError::new(
                                IngestErrorKind::Busy,
                                "the previous image is still being decoded",
                            ));
                        }
                        let (slots, counters, busy, section, image_log) = (
                            slots.clone(),
                            counters.clone(),
                            busy.clone(),
                            section.clone(),
                            image_log.clone(),
                        );
                        handle.spawn_blocking(move || {
                            match crate::pipeline::ingest::put_compressed_image(&slots, &section, &msg) {
                                Ok(()) => {
                                    counters.images.fetch_add(1, Ordering::Relaxed);
                                }
                                Err(e) => {
                                    counters.dropped.fetch_add(1, Ordering::Relaxed);
                                    if let Some(held_back) = image_log.ready() {
                                        tracing::warn!(
                                            input = "image",
                                            "dropped: {e} ({held_back} more dropped since the last line; all are counted in the status)"
                                        );
                                    }
                                }
                            }
                            busy.store(false, Ordering::Release);
                        });
                        Ok(())
                    }
                },
            ));
        }
    }
    Ok(())
}

/// Runs `handle` on every message of `sub` on a task of `rt` (the node
/// adopts it: it holds the subscription); its errors are logged once per
/// kind and counted.
fn pump<M: RosMessage + Clone + Send + Sync>(
    rt: &Handle,
    sub: Subscription<M>,
    input: &'static str,
    counters: Arc<InputCounters>,
    record: Option<Recording>,
    mut handle: impl FnMut(M) -> Result<(), IngestError> + Send + 'static,
) -> tokio::task::JoinHandle<()> {
    rt.spawn(async move {
        let mut log = LogOnce::default();
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let result = match item {
                Ok((msg, info)) => {
                    // As received (before any check): what the robot sent.
                    if let Some(r) = &record {
                        let log_time = super::ros_now().0.max(0) as u64;
                        let sent = info
                            .source_timestamp()
                            .map_or(log_time, |t| t.to_nanos().max(0) as u64);
                        r.handle.ros(&r.topic, r.qos, log_time, sent, msg.clone());
                    }
                    handle(msg)
                }
                Err(e) => Err(IngestError::new(
                    IngestErrorKind::Decode,
                    format!(
                        "{} does not decode: {}",
                        M::type_name(),
                        convoi_core::quoted::cut(&format!("{e:?}"))
                    ),
                )),
            };
            if let Err(e) = result {
                counters.dropped.fetch_add(1, Ordering::Relaxed);
                log.warn(input, &e);
            }
        }
    })
}
