//! The daemon's second state, [`Active`], and the step into it,
//! [`Configured::activate`]: the DDS node, the recorder, the subscriptions,
//! the publishers, the control and cmd_vel threads, the watchdog and the
//! reference loop (see [`daemon`](super::daemon)).

use super::actions::ActionBridge;
use super::configured::Configured;
use super::conflicts;
use super::daemon::Mode;
use super::daemon_errors::ActivateError;
use super::diagnostics::{Diagnostics, DiagnosticsSetup};
use super::goals::{self, GoalTaskHandle, GoalTaskInputs};
use super::inputs::{InputCounters, InputRecording, TopicGoals, subscribe_inputs};
use super::log_transitions::Transitions;
use super::outputs::{CmdVelStats, CmdVelThread, Outputs};
use super::realtime_grant;
use super::recording::start_recording;
use super::reference_loop::{ReferenceLoop, ReferenceStats};
use super::rosout::Rosout;
use super::sensor_frames::frames_from_tf;
use super::signals::StopSignals;
use super::systemd::{Notifier, spawn_watchdog, watchdog_interval};
use super::tf_listener::{self, SharedTf};
use super::tf_static::extrinsics_from_tf;
use super::{panic_stop, ros_now};
use crate::pipeline::clip_perception::ClipPerception;
use crate::pipeline::control::ControlLoop;
use crate::pipeline::http_vlm::{HttpVlm, query_deadline};
use crate::pipeline::mailbox::mailbox;
use crate::pipeline::realtime::{ControlThread, Granted, RealtimeOptions, StepOutput};
use crate::pipeline::reference_task::{ReferenceTask, TaskOptions};
use crate::pipeline::slots::InputSlots;
use convoi_core::config::{Catalogue, Extrinsics, ImageTransport, PlatformConfig};
use convoi_core::tf::TfBuffer;
use convoi_ros::node::{NodeConfig, RosNode};
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use tokio::runtime::Runtime;

/// The daemon active: its threads run and the robot can move. The fields
/// are in the order they can be dropped in.
pub struct Active {
    pub(super) mode: Mode,
    pub(super) notes: Vec<String>,
    pub(super) reference: Option<ReferenceLoop>,
    pub(super) reference_stats: Arc<ReferenceStats>,
    /// The goal task.
    pub(super) goals: GoalTaskHandle,
    pub(super) watchdog: Option<JoinHandle<()>>,
    /// Tells the watchdog to stop.
    pub(super) stop: Arc<AtomicBool>,
    pub(super) granted: Granted,
    pub(super) control: ControlThread,
    pub(super) cmd_vel: CmdVelThread,
    pub(super) cmd_stats: Arc<CmdVelStats>,
    /// The parts' levels for `/diagnostics`, report after report.
    pub(super) diagnostics: Diagnostics,
    /// The lines when an input goes stale or the mode changes.
    pub(super) transitions: Transitions,
    pub(super) signals: StopSignals,
    /// The log's forwarder to `/rosout` (`None`: `/rosout` could not be advertised).
    pub(super) rosout: Option<Rosout>,
    pub(super) outputs: Arc<Outputs>,
    pub(super) handle: Option<convoi_bag::RecorderHandle>,
    pub(super) recorder: Option<convoi_bag::Recorder>,
    pub(super) counters: Arc<InputCounters>,
    pub(super) slots: Arc<InputSlots>,
    pub(super) node: RosNode,
    pub(super) memory: Result<(), String>,
    pub(super) runtime: Arc<Runtime>,
    pub(super) notifier: Arc<Notifier>,
    pub(super) live: Option<Arc<convoi_live::LiveServer>>,
    pub(super) platform: PlatformConfig,
    pub(super) exit_after: Option<f64>,
    pub(super) stats_out: Option<PathBuf>,
}

impl Configured {
    /// Opens DDS and starts everything; logs `DDS node … joined domain …`,
    /// `mode …`, `real time: …` and `activated: …`.
    pub fn activate(self) -> Result<Active, ActivateError> {
        let Configured {
            mut platform,
            catalogue,
            base,
            domain,
            interfaces,
            vlm,
            mut notes,
            record_dir,
            live,
            exit_after,
            stats_out,
        } = self;
        let notifier = Arc::new(Notifier::from_env().map_err(ActivateError::NotifySocket)?);
        let runtime = Arc::new(
            tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .thread_name("convoi-io")
                .enable_all()
                .build()
                .map_err(ActivateError::Runtime)?,
        );
        let memory = realtime_grant::lock_memory(platform.realtime.lock_memory);
        let mut node = open_node(&runtime, &platform, domain, interfaces)?;
        // The log on /rosout from here on (a reader that joins within 10 s
        // still gets these lines).
        let rosout = match Rosout::start(&mut node, runtime.handle()) {
            Ok(r) => Some(r),
            Err(e) => {
                tracing::warn!("/rosout: {e}: the log goes to stderr only");
                None
            }
        };
        if platform.ros.use_sim_time {
            super::clock::subscribe_clock(&mut node, runtime.handle())?;
            tracing::info!(
                "ROS time is sim time: /clock (ros.use_sim_time); no input is trusted before the first /clock"
            );
        }
        if platform.ros.extrinsics == Extrinsics::TfStatic {
            extrinsics_from_tf(&mut node, &mut platform)?;
        }
        // The transform tree (/tf, /tf_static), from now on; sensor frames
        // left empty in the config are learnt from it.
        let counters = Arc::new(InputCounters::default());
        let tf: SharedTf = Arc::new(Mutex::new(TfBuffer::default()));
        tf_listener::listen(
            &mut node,
            &platform.ros,
            tf.clone(),
            counters.clone(),
            runtime.handle(),
        )?;
        frames_from_tf(&mut node, &mut platform, &tf)?;

        let camera = super::mode::camera(&platform.ros).is_ok();
        let clip = load_clip(&platform, &base, &catalogue, &mut notes);
        let mode = Mode::choose(vlm.is_some(), camera, clip.is_some());
        let clip_state = match &clip {
            Some(c) => Ok(c.models().to_string()),
            None => Err(notes.last().cloned().unwrap_or_default()),
        };
        match mode {
            Mode::Convoi => tracing::info!(mode = mode.as_str(), notes = ?notes, "mode {mode}"),
            // A fallback: the robot drives, but not as configured.
            Mode::Dwa => tracing::warn!(
                mode = mode.as_str(),
                notes = ?notes,
                "mode {mode}: plain DWA toward the goal, no VLM reference paths"
            ),
        }

        let slots = Arc::new(InputSlots::new(platform.robot.max_linear_velocity));
        let (recorder, handle) = start_recording(
            &node,
            &platform,
            record_dir.as_deref(),
            live.clone(),
            mode,
            &notes,
        )?;

        // Plain DWA plans on no image: the camera is subscribed only to be
        // recorded (`[record] images`, or the live view), undecoded, so that
        // the recording can be replayed with `--vlm live` later.
        let mut inputs = platform.ros.clone();
        let record_images = handle.is_some() && (platform.record.images || live.is_some());
        if mode != Mode::Convoi && !record_images {
            inputs.image_transport = ImageTransport::None;
        }
        // The goal task brings goals from any frame into odom through the
        // transform tree and judges them on the control steps.
        let cmd_stats = Arc::new(CmdVelStats::default());
        let actions = ActionBridge::create(&mut node, &platform, runtime.handle())?;
        let (goals, goal_task) = goals::spawn(
            runtime.handle(),
            &platform,
            GoalTaskInputs {
                slots: slots.clone(),
                tf: tf.clone(),
                cmd_vel: cmd_stats.clone(),
            },
            Some(actions),
            std::time::Duration::from_secs_f64(1.0 / platform.planner.rate_hz),
        );
        // It holds the action servers.
        node.adopt(goal_task);
        let topic_goals = TopicGoals {
            handle: goals.clone(),
            honour_yaw: !platform.goal.ignore_yaw,
            max_linear_velocity: platform.robot.max_linear_velocity,
        };
        subscribe_inputs(
            &mut node,
            &inputs,
            slots.clone(),
            counters.clone(),
            runtime.handle(),
            InputRecording {
                recorder: handle.as_ref(),
                images: platform.record.images || live.is_some(),
                pipeline_images: mode == Mode::Convoi,
            },
            topic_goals.clone(),
        )?;
        // Goals from the live view's viewers go where the goal topic's go.
        if let Some(l) = live.as_deref().filter(|_| platform.live.accept_goals) {
            super::live_goals::accept(
                l,
                &platform,
                topic_goals,
                handle.clone(),
                counters.clone(),
                runtime.handle().clone(),
            );
        }
        // Other writers on the topics convoi reads and on its cmd_vel, from discovery.
        let watched = conflicts::watched_topics(&node, &inputs, &counters.conflicts)?;
        let watch = conflicts::watch(
            runtime.handle(),
            node.discovery(),
            watched,
            counters.clone(),
        );
        node.adopt(watch);
        let outputs = Arc::new(Outputs::advertise(
            &mut node,
            &platform.ros,
            handle.clone(),
        )?);

        // From here on the robot can move: a stop signal or a panic in any
        // thread goes through deactivate (zero twists, files closed).
        let signals = StopSignals::install(runtime.handle()).map_err(ActivateError::Signals)?;
        panic_stop::install();
        let (mut writer, reader) = mailbox(StepOutput::default());
        let ready = notifier.clone();
        let (cmd_vel, cmd_thread) = CmdVelThread::start(
            &mut node,
            &platform.ros,
            reader,
            cmd_stats.clone(),
            handle.clone(),
            move || {
                tracing::info!("first scan planned on: ready");
                if let Err(e) = ready.send("READY=1") {
                    tracing::warn!("sd_notify READY=1: {e}");
                }
            },
        )?;
        writer.wake(cmd_thread);
        let rt = &platform.realtime;
        let control = ControlThread::spawn(
            ControlLoop::new(&platform),
            slots.clone(),
            RealtimeOptions {
                rate_hz: platform.planner.rate_hz,
                priority: rt.priority,
                cpus: rt.cpus.clone(),
                wake_on_scan: rt.wake_on_scan,
                on_start: None,
            },
            || {
                panic_stop::inject("control");
                ros_now()
            },
            writer,
        )
        .map_err(ActivateError::ControlThread)?;
        let granted = control.granted().clone();
        realtime_grant::report(&granted, &memory, rt)?;
        let diagnostics = Diagnostics::new(DiagnosticsSetup {
            node: platform.ros.node_name.clone(),
            topics: [
                node.resolve(&platform.ros.scan_topic),
                node.resolve(&platform.ros.odom_topic),
                node.resolve(
                    match platform.ros.image_transport {
                        ImageTransport::Compressed => platform.ros.compressed_image_topic(),
                        _ => platform.ros.image_topic.clone(),
                    }
                    .as_str(),
                ),
            ],
            stale_after_s: platform.planner.stale_after,
            image_max_age_s: platform.ros.image_max_age_s,
            camera_used: mode == Mode::Convoi,
            rate_hz: platform.planner.rate_hz,
            sched_fifo: granted.fifo.clone(),
            memory: memory.clone(),
            clip: clip_state,
            record_dir: record_dir.clone(),
        });
        let transitions = Transitions::new(&diagnostics.setup().topics, &platform);
        let stop = Arc::new(AtomicBool::new(false));
        let watchdog = match watchdog_interval() {
            Some(interval) if notifier.enabled() => {
                tracing::info!(
                    "systemd watchdog every {interval:?}, pinged from the control thread's heartbeat"
                );
                Some(
                    spawn_watchdog(notifier.clone(), control.stats(), interval, stop.clone())
                        .map_err(ActivateError::Watchdog)?,
                )
            }
            _ => None,
        };

        let reference_stats = Arc::new(ReferenceStats::default());
        let reference = match (vlm, clip) {
            (Some(client), Some(clip)) if camera => {
                let live = HttpVlm::on_runtime(client, runtime.clone());
                tracing::info!("VLM: {}", live.describe());
                let task = ReferenceTask::new(
                    &platform,
                    &catalogue,
                    TaskOptions {
                        image_max_age: platform.ros.image_max_age_s,
                        no_cbp: platform.vlm.no_cbp,
                        ..TaskOptions::default()
                    },
                )
                .map_err(ActivateError::Camera)?;
                Some(
                    ReferenceLoop::start(
                        task,
                        Box::new(clip),
                        live,
                        query_deadline(&platform.vlm),
                        slots.clone(),
                        outputs.clone(),
                        reference_stats.clone(),
                        ros_now,
                        handle.clone(),
                    )
                    .map_err(ActivateError::ReferenceLoop)?,
                )
            }
            _ => None,
        };
        tracing::info!(
            "activated: subscribed {}, {}, {}, publishing {}",
            platform.ros.scan_topic,
            platform.ros.odom_topic,
            platform.ros.goal_topic,
            platform.ros.cmd_vel_topic
        );
        Ok(Active {
            mode,
            notes,
            reference,
            reference_stats,
            goals,
            watchdog,
            stop,
            granted,
            control,
            cmd_vel,
            cmd_stats,
            diagnostics,
            transitions,
            signals,
            rosout,
            outputs,
            handle,
            recorder,
            counters,
            slots,
            node,
            memory,
            runtime,
            notifier,
            live,
            platform,
            exit_after,
            stats_out,
        })
    }
}

/// The DDS node in `domain` on `interfaces`, its spinner on `runtime`.
fn open_node(
    runtime: &Runtime,
    platform: &PlatformConfig,
    domain: u16,
    interfaces: Vec<IpAddr>,
) -> Result<RosNode, ActivateError> {
    let mut node = RosNode::new(&NodeConfig {
        domain_id: domain,
        namespace: platform.ros.namespace.clone(),
        name: platform.ros.node_name.clone(),
        interfaces: interfaces.clone(),
    })?;
    tracing::info!(
        domain,
        interfaces = ?interfaces,
        "DDS node {} joined domain {domain}",
        platform.ros.node_name
    );
    node.spin_on(runtime.handle())?;
    Ok(node)
}

/// Perception: CLIP when configured and loadable, with a note either way.
/// CoNVOI needs it (the context picks the behaviour prompt, the paved check
/// guards extrapolation); without it the daemon runs plain DWA.
fn load_clip(
    platform: &PlatformConfig,
    base: &std::path::Path,
    catalogue: &Catalogue,
    notes: &mut Vec<String>,
) -> Option<ClipPerception> {
    match super::mode::clip(&platform.clip, base, catalogue) {
        Ok(clip) => {
            notes.push(super::mode::clip_note(&clip));
            Some(clip)
        }
        Err(why) => {
            notes.push(why);
            None
        }
    }
}
