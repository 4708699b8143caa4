//! `convoi run`: the daemon on the robot. Lifecycle, one log line per step:
//! configure (config, catalogue, VLM keys, the interfaces, the recording
//! directory, the live view's port — every failure reported before DDS
//! opens, exit 78 so systemd does not restart-loop) →
//! activate (DDS node, control thread, publishers, reference task) → run
//! until SIGTERM, SIGINT, SIGHUP or SIGQUIT (or a panic in any thread) →
//! deactivate (zero twist, stop the tasks, close the files; exit 0, or 70
//! after a panic).

use crate::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_core::config::{Extrinsics, ImageTransport, PlatformConfig, RosSection};
use convoi_daemon::live_view::{self, LiveTap};
use convoi_daemon::pipeline::clip_perception::ClipPerception;
use convoi_daemon::pipeline::control::ControlLoop;
use convoi_daemon::pipeline::decisions::record_decision;
use convoi_daemon::pipeline::http_vlm::{HttpVlm, query_deadline};
use convoi_daemon::pipeline::mailbox::mailbox;
use convoi_daemon::pipeline::mounts::mount_transforms;
use convoi_daemon::pipeline::realtime::{ControlThread, RealtimeOptions, StepOutput};
use convoi_daemon::pipeline::reference_task::{DecisionRecord, ReferenceTask, TaskOptions};
use convoi_daemon::pipeline::rt_sys;
use convoi_daemon::pipeline::slots::InputSlots;
use convoi_daemon::robot::conflicts;
use convoi_daemon::robot::inputs::{InputCounters, subscribe_inputs};
use convoi_daemon::robot::outputs::{CmdVelStats, CmdVelThread, Outputs};
use convoi_daemon::robot::preflight;
use convoi_daemon::robot::reference_loop::{ReferenceLoop, ReferenceStats};
use convoi_daemon::robot::signals::StopSignals;
use convoi_daemon::robot::status::{StatusSources, status_json, status_line};
use convoi_daemon::robot::systemd::{Notifier, spawn_watchdog, watchdog_interval};
use convoi_daemon::robot::{panic_stop, ros_now};
use convoi_ros::node::{NodeConfig, Qos, RosNode, domain_from_env};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Exit code of a configuration error (sysexits' EX_CONFIG): the unit's
/// `RestartPreventExitStatus=78` keeps systemd from restarting into it.
pub const EXIT_CONFIG: u8 = 78;

/// Exit code after a panic in one of its threads (sysexits' EX_SOFTWARE),
/// once the robot was stopped and the files closed: systemd restarts it.
pub const EXIT_SOFTWARE: u8 = 70;

/// Arguments of `convoi run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The platform TOML (with its `[ros]` and `[realtime]` sections).
    #[arg(long)]
    pub config: PathBuf,
    /// Stop by itself after this many seconds (for measurements and tests).
    #[arg(long)]
    pub exit_after: Option<f64>,
    /// Record every input, output and decision as MCAP into this directory
    /// (overrides `[record] directory`).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// At exit, write the timing figures (control period error, step time,
    /// scan → cmd_vel latency, missed periods) as JSON to this file.
    #[arg(long)]
    pub stats_out: Option<PathBuf>,
}

/// What `configure` resolved.
struct Configured {
    platform: PlatformConfig,
    catalogue: convoi_core::config::Catalogue,
    base: PathBuf,
    domain: u16,
    interfaces: Vec<std::net::IpAddr>,
    vlm: Option<convoi_vlm::VlmClient>,
    notes: Vec<String>,
    record_dir: Option<PathBuf>,
    live: Option<Arc<convoi_live::LiveServer>>,
}

/// Runs the daemon.
pub fn run(args: &RunArgs) -> ExitCode {
    let configured = match configure(args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}", convoi_daemon::error_text::error_text(&e));
            tracing::error!(
                "configuration failed: {}",
                convoi_daemon::error_text::error_text(&e)
            );
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    match activate_and_run(args, configured) {
        Ok(()) if panic_stop::panicked() => ExitCode::from(EXIT_SOFTWARE),
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", convoi_daemon::error_text::error_text(&e));
            ExitCode::FAILURE
        }
    }
}

fn configure(args: &RunArgs) -> Result<Configured> {
    let loaded = config_file::load(&args.config)?;
    let platform = loaded.platform;
    let base = args
        .config
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .to_path_buf();
    let (domain, from) = domain_from_env(platform.ros.domain_id)?;
    let interfaces = platform.ros.interface_addrs().map_err(|e| anyhow!(e))?;
    let missing = preflight::interfaces_not_on_host(&platform.ros);
    if !missing.is_empty() {
        return Err(anyhow!("{}", missing.join("; ")));
    }
    let record_dir = record_directory(args, &platform.record)?;
    let mut notes = Vec::new();
    let vlm = if platform.vlm.provider.is_empty() {
        notes.push("no [[vlm.provider]] is configured".to_string());
        None
    } else {
        match convoi_vlm::VlmClient::from_config(&platform.vlm) {
            Ok(c) => Some(c),
            Err(e) => {
                notes.push(format!("the VLM cannot be used: {e}"));
                None
            }
        }
    };
    if vlm.is_none() && platform.vlm.required {
        return Err(anyhow!(
            "vlm.required = true, but {}",
            notes.last().map_or("no VLM is usable", |s| s.as_str())
        ));
    }
    if platform.ros.image_transport == ImageTransport::None {
        notes.push("ros.image_transport = \"none\": no camera".to_string());
    }
    // The reference task needs a usable camera model even when unused.
    platform
        .camera
        .homography()
        .map_err(|e| anyhow!("[camera]: {e}"))?;
    // Last: the live view's port (a port taken is a configuration error too).
    let live = match platform.live.address() {
        Some(addr) => Some(
            live_view::start(addr, &platform.ros.node_name)
                .with_context(|| format!("[live] listen = {addr}"))?,
        ),
        None => None,
    };
    tracing::info!(
        config = %args.config.display(),
        domain,
        domain_from = from,
        "configured: platform {}, catalogue {}",
        platform.platform.name,
        loaded.catalogue_path.display()
    );
    Ok(Configured {
        catalogue: loaded.catalogue,
        platform,
        base,
        domain,
        interfaces,
        vlm,
        notes,
        record_dir,
        live,
    })
}

/// Where to record (`--record` over `record.directory`), checked to be a
/// directory files can be created in.
fn record_directory(
    args: &RunArgs,
    section: &convoi_core::config::RecordSection,
) -> Result<Option<PathBuf>> {
    let (key, dir) = match (&args.record, section.directory.is_empty()) {
        (Some(dir), _) => ("--record", dir.clone()),
        (None, false) => ("record.directory", PathBuf::from(&section.directory)),
        (None, true) => return Ok(None),
    };
    preflight::record_directory(key, &dir).map_err(|e| anyhow!(e))?;
    Ok(Some(dir))
}

/// Locks memory when it cannot starve the process later: only with an
/// unlimited RLIMIT_MEMLOCK (or as root), since with MCL_FUTURE every later
/// allocation must fit under the limit.
fn lock_memory(wanted: bool) -> Result<(), String> {
    if !wanted {
        return Err("not asked for (realtime.lock_memory = false)".into());
    }
    let (_, memlock) = rt_sys::rt_limits();
    if memlock.is_some() && !rt_sys::is_root() {
        return Err(format!(
            "RLIMIT_MEMLOCK is {} bytes, not unlimited (LimitMEMLOCK=infinity in the unit)",
            memlock.unwrap_or(0)
        ));
    }
    rt_sys::lock_memory().map_err(|e| e.to_string())
}

/// base_frame → lidar_frame (and camera_frame) from `/tf_static`.
fn extrinsics_from_tf(node: &mut RosNode, platform: &mut PlatformConfig) -> Result<()> {
    let ros: RosSection = platform.ros.clone();
    let sub = node.subscribe::<convoi_ros::msgs::TfMessage>("/tf_static", Qos::Latched)?;
    let want_camera =
        ros.image_transport != ImageTransport::None && platform.camera.homography.is_none();
    let deadline = Instant::now() + Duration::from_secs_f64(ros.tf_static_timeout_s);
    let (mut lidar, mut camera) = (false, !want_camera);
    while !(lidar && camera) {
        if Instant::now() > deadline {
            return Err(anyhow!(
                "ros.extrinsics = \"tf_static\": no {} on /tf_static within {} s",
                [
                    (!lidar).then(|| format!("{} → {}", ros.base_frame, ros.lidar_frame)),
                    (!camera).then(|| format!("{} → {}", ros.base_frame, ros.camera_frame)),
                ]
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
                .join(" or "),
                ros.tf_static_timeout_s
            ));
        }
        match sub.take() {
            Ok(Some((msg, _))) => {
                for t in msg
                    .transforms
                    .iter()
                    .filter(|t| t.header.frame_id == ros.base_frame)
                {
                    let (pose, z, roll, pitch) = match convoi_ros::convert::transform_pose(t) {
                        Ok(p) => p,
                        Err(e) => {
                            tracing::warn!(child = %convoi_core::quoted::cut(&t.child_frame_id), "/tf_static: transform skipped: {e}");
                            continue;
                        }
                    };
                    if t.child_frame_id == ros.lidar_frame {
                        platform.lidar.x = pose.x;
                        platform.lidar.y = pose.y;
                        platform.lidar.yaw_deg = pose.yaw.to_degrees();
                        lidar = true;
                    } else if want_camera && t.child_frame_id == ros.camera_frame {
                        let c = &mut platform.camera;
                        (c.x, c.y, c.z) = (pose.x, pose.y, z);
                        (c.roll_deg, c.pitch_deg, c.yaw_deg) =
                            (roll.to_degrees(), pitch.to_degrees(), pose.yaw.to_degrees());
                        camera = true;
                    }
                }
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => tracing::warn!("/tf_static: {e:?}"),
        }
    }
    tracing::info!(
        lidar = ?(platform.lidar.x, platform.lidar.y, platform.lidar.yaw_deg),
        "extrinsics from /tf_static"
    );
    Ok(())
}

/// Starts the recorder thread: into `dir` (`convoi-<unix seconds>-<index>.mcap`,
/// a new file at the size or age limit), into the live view, or both.
fn start_recorder(
    dir: Option<&Path>,
    section: &convoi_core::config::RecordSection,
    camera_topics: [String; 2],
    live: Option<Arc<convoi_live::LiveServer>>,
    control_cpus: &[usize],
) -> Result<Option<convoi_bag::Recorder>> {
    let mut exclude: std::collections::HashSet<String> = section.exclude.iter().cloned().collect();
    // Without `images`, the camera is not recorded (the live view still shows it).
    if !section.images {
        exclude.extend(camera_topics);
    }
    // Compression is background work: below the robot's other threads, and
    // off the control thread's CPUs when it has its own.
    let others = (!control_cpus.is_empty())
        .then(|| rt_sys::cpus_except(control_cpus))
        .filter(|o| !o.is_empty());
    let on_start = move || {
        if let Err(e) = rt_sys::lower_priority(10) {
            tracing::debug!("recorder priority: {e}");
        }
        if let Some(others) = others
            && let Err(e) = rt_sys::set_affinity(&others)
        {
            tracing::debug!("recorder CPUs {others:?}: {e}");
        }
    };
    let options = convoi_bag::RecorderOptions {
        capacity: section.queue,
        exclude,
        tap: live.map(|l| Box::new(LiveTap(l)) as Box<dyn convoi_bag::Tap>),
        on_start: Some(Box::new(on_start)),
    };
    let Some(dir) = dir else {
        if options.tap.is_none() {
            return Ok(None);
        }
        return Ok(Some(convoi_bag::Recorder::start_with(
            convoi_bag::Target::None,
            options,
        )?));
    };
    let series = convoi_bag::Series::start(convoi_bag::SeriesOptions {
        directory: dir.to_path_buf(),
        prefix: "convoi".into(),
        bag: convoi_bag::BagOptions {
            flush_interval: Duration::from_secs_f64(section.flush_interval_s),
            ..convoi_bag::BagOptions::default()
        },
        max_bytes: section.max_file_bytes(),
        max_duration: section.max_file_seconds().map(Duration::from_secs_f64),
    })
    .with_context(|| format!("cannot record into {}", dir.display()))?;
    tracing::info!(
        max_file_mb = section.max_file_mb,
        max_file_minutes = section.max_file_minutes,
        "recording to {}",
        series.current_path().display()
    );
    Ok(Some(convoi_bag::Recorder::start_with(
        convoi_bag::Target::Series(series),
        options,
    )?))
}

fn activate_and_run(args: &RunArgs, c: Configured) -> Result<()> {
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
    } = c;
    let notifier = Arc::new(Notifier::from_env().context("NOTIFY_SOCKET")?);
    let runtime = Arc::new(
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("convoi-io")
            .enable_all()
            .build()
            .context("cannot start the async runtime")?,
    );
    let memory = lock_memory(platform.realtime.lock_memory);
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
    let spinner = node.spinner()?;
    runtime.spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::error!("DDS spinner: {e:?}");
        }
    });
    if platform.ros.extrinsics == Extrinsics::TfStatic {
        extrinsics_from_tf(&mut node, &mut platform)?;
    }

    // Perception: CLIP when configured and loadable. CoNVOI needs it (the
    // context picks the behaviour prompt, the paved check guards
    // extrapolation); without it the daemon runs plain DWA.
    let camera = platform.ros.image_transport != ImageTransport::None;
    let clip = match ClipPerception::load(&platform.clip, &base, &catalogue) {
        Ok(Some(clip)) => {
            notes.push(format!("context detection: CLIP ({})", clip.models()));
            Some(clip)
        }
        Ok(None) => {
            notes.push("no [clip] model is configured (CoNVOI needs CLIP for the context)".into());
            None
        }
        Err(e) => {
            notes.push(format!("[clip] cannot be used: {e}"));
            None
        }
    };
    let mode = if vlm.is_some() && camera && clip.is_some() {
        "convoi"
    } else {
        "dwa"
    };
    tracing::info!(mode, notes = ?notes, "mode {mode}");

    let slots = Arc::new(InputSlots::new(platform.robot.max_linear_velocity));
    let counters = Arc::new(InputCounters::default());
    // Recording: every input as received, every output, every decision.
    let camera_topics = [
        node.resolve(&platform.ros.image_topic),
        node.resolve(&platform.ros.compressed_image_topic()),
    ];
    let recorder = start_recorder(
        record_dir.as_deref(),
        &platform.record,
        camera_topics,
        live.clone(),
        &platform.realtime.cpus,
    )?;
    let handle = recorder.as_ref().and_then(|r| r.handle());
    if let Some(h) = &handle {
        // The mounts as the platform file states them (or /tf_static gave them).
        let now = ros_now();
        let t = now.0.max(0) as u64;
        h.ros(
            "/tf_static",
            Qos::Latched,
            t,
            t,
            mount_transforms(&platform, now),
        );
        record_decision(
            h,
            &DecisionRecord::Mode {
                t: ros_now().as_secs_f64(),
                mode: mode.to_string(),
                notes: notes.clone(),
            },
        );
    }

    // Plain DWA uses no camera: its images are not subscribed (nor decoded).
    let mut inputs = platform.ros.clone();
    if mode != "convoi" {
        inputs.image_transport = ImageTransport::None;
    }
    subscribe_inputs(
        &mut node,
        &inputs,
        slots.clone(),
        counters.clone(),
        runtime.handle(),
        handle.as_ref(),
        platform.record.images || live.is_some(),
    )?;
    // Other writers on the topics convoi reads and on its cmd_vel, from discovery.
    let watched = conflicts::watched_topics(&node, &inputs, &counters.conflicts)?;
    conflicts::watch(
        runtime.handle(),
        node.discovery(),
        watched,
        counters.clone(),
    );
    let outputs = Arc::new(Outputs::advertise(
        &mut node,
        &platform.ros,
        handle.clone(),
    )?);

    // From here on the robot can move: a stop signal or a panic in any
    // thread goes through deactivate (zero twists, files closed).
    let mut signals = StopSignals::install(runtime.handle()).context("signal handlers")?;
    panic_stop::install();
    let (mut writer, reader) = mailbox(StepOutput::default());
    let cmd_stats = Arc::new(CmdVelStats::default());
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
            on_start: None,
        },
        || {
            panic_stop::inject("control");
            ros_now()
        },
        writer,
    )
    .context("cannot start the control thread")?;
    let granted = control.granted().clone();
    let (rtprio, memlock) = rt_sys::rt_limits();
    let say = |r: &Option<Result<String, String>>| match r {
        None => "not asked for".to_string(),
        Some(Ok(s)) => s.clone(),
        Some(Err(e)) => format!("refused ({e})"),
    };
    tracing::info!(
        "real time: SCHED_FIFO {}; memory lock {}; CPU affinity {} (RLIMIT_RTPRIO {}, RLIMIT_MEMLOCK {})",
        say(&granted
            .fifo
            .clone()
            .map(|r| r.map(|p| format!("granted at priority {p}")))),
        match &memory {
            Ok(()) => "granted".to_string(),
            Err(e) => format!("not granted: {e}"),
        },
        say(&granted
            .affinity
            .clone()
            .map(|r| r.map(|c| format!("granted {c:?}")))),
        rtprio.map_or("unlimited".into(), |v| v.to_string()),
        memlock.map_or("unlimited".into(), |v| v.to_string()),
    );
    if rt.required && (!matches!(granted.fifo, Some(Ok(_))) || (rt.lock_memory && memory.is_err()))
    {
        return Err(anyhow!(
            "realtime.required = true, but SCHED_FIFO or the memory lock was not granted (see the log line above)"
        ));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let watchdog = match watchdog_interval() {
        Some(interval) if notifier.enabled() => {
            tracing::info!(
                "systemd watchdog every {interval:?}, pinged from the control thread's heartbeat"
            );
            Some(spawn_watchdog(
                notifier.clone(),
                control.stats(),
                interval,
                stop.clone(),
            )?)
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
            .map_err(|e| anyhow!("[camera]: {e}"))?;
            Some(ReferenceLoop::start(
                task,
                Box::new(clip),
                live,
                query_deadline(&platform.vlm),
                slots.clone(),
                outputs.clone(),
                reference_stats.clone(),
                ros_now,
                handle.clone(),
            )?)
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

    // Status once per interval, until a signal or --exit-after.
    let stats = control.stats();
    let recording = recorder.as_ref().map(convoi_bag::Recorder::stats);
    let status_every = Duration::from_secs_f64(platform.realtime.status_interval_s);
    let exit_after = args.exit_after.map(Duration::from_secs_f64);
    let started = Instant::now();
    let signal = runtime.block_on(async {
        let mut tick = tokio::time::interval(status_every);
        let mut missed_before = 0;
        loop {
            tokio::select! {
                name = signals.recv() => return Ok::<_, anyhow::Error>(name),
                _ = panic_stop::wait() => return Ok("a panic"),
                _ = tick.tick() => {
                    panic_stop::inject("main");
                    let json = status_json(&StatusSources {
                        mode,
                        notes: &notes,
                        slots: &slots,
                        inputs: &counters,
                        control: &stats,
                        cmd_vel: &cmd_stats,
                        reference: reference.is_some().then_some(reference_stats.as_ref()),
                        recording: recording.as_deref(),
                        live: live.as_deref(),
                    }, ros_now());
                    let _ = notifier.send(&format!("STATUS={}", status_line(&json)));
                    outputs.status(ros_now(), json.to_string());
                    // Overruns go into the decision stream as they happen.
                    let missed = stats.missed.load(Ordering::Relaxed);
                    if missed > missed_before && let Some(h) = &handle {
                        record_decision(h, &DecisionRecord::Overrun {
                            t: ros_now().as_secs_f64(),
                            missed: missed - missed_before,
                            total_missed: missed,
                            worst_period_error_us: stats.period_error.summary().max_us as u64,
                        });
                    }
                    missed_before = missed;
                    if exit_after.is_some_and(|d| started.elapsed() >= d) {
                        return Ok("--exit-after");
                    }
                }
            }
        }
    })?;

    tracing::info!("{signal}: deactivating");
    let _ = notifier.send("STOPPING=1");
    stop.store(true, Ordering::Relaxed);
    if let Some(r) = reference {
        r.stop();
    }
    drop(control);
    cmd_vel.stop();
    if let Some(w) = watchdog {
        let _ = w.join();
    }
    if let Some(r) = recorder {
        let stats = r.stats();
        match r.finish() {
            Ok(files) => tracing::info!(
                written = stats.written.load(Ordering::Relaxed),
                dropped = stats.dropped.load(Ordering::Relaxed),
                "recording finished: {}",
                files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Err(e) => tracing::error!("recording: {e}"),
        }
    }
    if let Some(path) = &args.stats_out {
        let json = serde_json::json!({
            "seconds": started.elapsed().as_secs_f64(),
            "rate_hz": platform.planner.rate_hz,
            "sched_fifo": matches!(granted.fifo, Some(Ok(_))),
            "memory_locked": memory.is_ok(),
            "cycles": stats.cycles.load(Ordering::Relaxed),
            "missed_periods": stats.missed.load(Ordering::Relaxed),
            "period_error_us": stats.period_error.summary(),
            "step_us": stats.step_time.summary(),
            "scan_to_cmd_vel_us": cmd_stats.latency.summary(),
            "cmd_vel_published": cmd_stats.published.load(Ordering::Relaxed),
            "queries": reference_stats.queries.load(Ordering::Relaxed),
            "answers": reference_stats.answers.load(Ordering::Relaxed),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    tracing::info!("stopped: zero velocity published");
    Ok(())
}
