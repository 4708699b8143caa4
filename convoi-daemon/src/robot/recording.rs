//! The daemon's recorder thread: every input, output and decision into an
//! MCAP series, into the live view, or both; it starts with the mounts and
//! the mode.

use super::daemon::Mode;
use super::daemon_errors::ActivateError;
use super::ros_now;
use crate::pipeline::decisions::record_decision;
use crate::pipeline::live_view::LiveTap;
use crate::pipeline::mounts::mount_transforms;
use crate::pipeline::reference_task::DecisionRecord;
use crate::pipeline::rt_sys;
use convoi_core::config::{PlatformConfig, RecordSection};
use convoi_ros::node::{Qos, RosNode};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Starts the recorder (see [`start_recorder`]) and records what holds from
/// the start: the mounts on `/tf_static` and the mode with its notes.
pub(super) fn start_recording(
    node: &RosNode,
    platform: &PlatformConfig,
    dir: Option<&Path>,
    live: Option<Arc<convoi_live::LiveServer>>,
    mode: Mode,
    notes: &[String],
) -> Result<
    (
        Option<convoi_bag::Recorder>,
        Option<convoi_bag::RecorderHandle>,
    ),
    ActivateError,
> {
    // Recording: every input as received, every output, every decision.
    let camera_topics = [
        node.resolve(&platform.ros.image_topic),
        node.resolve(&platform.ros.compressed_image_topic()),
    ];
    let recorder = start_recorder(
        dir,
        &platform.record,
        camera_topics,
        live,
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
            mount_transforms(platform, now),
        );
        record_decision(
            h,
            &DecisionRecord::Mode {
                t: ros_now().as_secs_f64(),
                mode: mode.as_str().to_string(),
                notes: notes.to_vec(),
            },
        );
    }
    Ok((recorder, handle))
}

/// Starts the recorder thread: into `dir` (`convoi-<unix seconds>-<index>.mcap`,
/// a new file at the size or age limit), into the live view, or both; `None`
/// when there is neither.
fn start_recorder(
    dir: Option<&Path>,
    section: &RecordSection,
    camera_topics: [String; 2],
    live: Option<Arc<convoi_live::LiveServer>>,
    control_cpus: &[usize],
) -> Result<Option<convoi_bag::Recorder>, ActivateError> {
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
        return convoi_bag::Recorder::start_with(convoi_bag::Target::None, options)
            .map(Some)
            .map_err(ActivateError::Recorder);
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
    .map_err(|source| ActivateError::Recording {
        dir: dir.to_path_buf(),
        source,
    })?;
    tracing::info!(
        max_file_mb = section.max_file_mb,
        max_file_minutes = section.max_file_minutes,
        "recording to {}",
        series.current_path().display()
    );
    convoi_bag::Recorder::start_with(convoi_bag::Target::Series(series), options)
        .map(Some)
        .map_err(ActivateError::Recorder)
}
