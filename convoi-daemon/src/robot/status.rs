//! The daemon's state in one JSON object (the status topic, once a
//! second) and one line (systemd's STATUS=).

use super::inputs::InputCounters;
use super::outputs::CmdVelStats;
use super::reference_loop::ReferenceStats;
use crate::pipeline::control::{ControlStatus, StaleInput};
use crate::pipeline::realtime::LoopStats;
use crate::pipeline::slots::InputSlots;
use convoi_core::planner::PlanOutcome;
use convoi_core::scan::ScanError;
use convoi_core::time::Stamp;
use std::sync::atomic::Ordering;

/// Everything the status reads.
pub struct StatusSources<'a> {
    /// `convoi` (VLM reference paths) or `dwa` (plain DWA).
    pub mode: &'a str,
    /// Why the mode is what it is, and what context detection is.
    pub notes: &'a [String],
    /// The inputs.
    pub slots: &'a InputSlots,
    /// Input counters.
    pub inputs: &'a InputCounters,
    /// The control thread's counters.
    pub control: &'a LoopStats,
    /// The cmd_vel publisher's counters.
    pub cmd_vel: &'a CmdVelStats,
    /// The reference loop's counters, when it runs.
    pub reference: Option<&'a ReferenceStats>,
    /// The recorder's counters and health, when it runs.
    pub recording: Option<&'a convoi_bag::RecorderStats>,
    /// The live view, when it is served.
    pub live: Option<&'a convoi_live::LiveServer>,
}

/// The control status in words.
pub fn describe(status: ControlStatus) -> &'static str {
    match status {
        ControlStatus::Planned(PlanOutcome::GoalReached) => "goal reached",
        ControlStatus::Planned(PlanOutcome::Drive {
            used_reference: true,
            ..
        }) => "driving on the reference path",
        ControlStatus::Planned(PlanOutcome::Drive { .. }) => "driving toward the goal",
        ControlStatus::Planned(_) => "no admissible velocity",
        ControlStatus::TurningToGoal { .. } => "at the goal, turning to its heading",
        ControlStatus::NoGoal => "waiting for a goal",
        ControlStatus::BadGoal => "stopped: the goal is not a finite point",
        ControlStatus::Stale(StaleInput::Scan) => "stopped: no recent scan",
        ControlStatus::Stale(StaleInput::Odometry) => "stopped: no recent odometry",
        ControlStatus::BadScan(ScanError::MostlyInvalid { .. } | ScanError::NoReadings) => {
            "stopped: no scan (its readings are mostly invalid or missing)"
        }
        ControlStatus::BadScan(ScanError::BeamCount { .. }) => {
            "stopped: the scan's ranges do not match its angles"
        }
        ControlStatus::BadScan(ScanError::RangeMaxTooShort { .. }) => {
            "stopped: the scan's range_max is too short to stop within"
        }
        ControlStatus::BadScan(_) => "stopped: unusable scan header",
        ControlStatus::OdometryJump(_) => {
            "stopped: the odometry jumped farther than the robot can drive"
        }
    }
}

fn age(now: Stamp, stamp: Option<Stamp>) -> serde_json::Value {
    stamp.map_or(serde_json::Value::Null, |s| {
        serde_json::json!((now.seconds_since(s) * 1000.0).round() / 1000.0)
    })
}

/// The status JSON at `now`.
pub fn status_json(s: &StatusSources<'_>, now: Stamp) -> serde_json::Value {
    let last = s.cmd_vel.last.load_full();
    let (state, v, w) = match last.as_deref() {
        Some(o) => (
            describe(o.output.status),
            o.output.command.v,
            o.output.command.w,
        ),
        None => ("starting", 0.0, 0.0),
    };
    // What is wrong with the scan, in full, while it stops the robot.
    let scan_problem = last.as_deref().and_then(|o| match o.output.status {
        ControlStatus::BadScan(e) => Some(e.to_string()),
        _ => None,
    });
    // How far the odometry jumped, while it stops the robot.
    let odometry_problem = last.as_deref().and_then(|o| match o.output.status {
        ControlStatus::OdometryJump(j) => Some(j.to_string()),
        _ => None,
    });
    let period = s.control.period_error.summary();
    let latency = s.cmd_vel.latency.summary();
    let context = s
        .reference
        .and_then(|r| r.context.load_full())
        .and_then(|c| serde_json::from_str::<serde_json::Value>(&c).ok());
    serde_json::json!({
        "mode": s.mode,
        "notes": s.notes,
        "state": state,
        "scan_problem": scan_problem,
        "odometry_problem": odometry_problem,
        "cmd_vel": {"v": v, "w": w},
        "goal": s.slots.goal.load().as_deref().map(|g| [g.value.position.0, g.value.position.1]),
        "context": context,
        "input_age_s": {
            "scan": age(now, s.slots.scan.load().as_deref().map(|x| x.stamp)),
            "odom": age(now, s.slots.odom.load().as_deref().map(|x| x.stamp)),
            "image": age(now, s.slots.image.load().as_deref().map(|x| x.stamp)),
        },
        "received": {
            "scans": s.inputs.scans.load(Ordering::Relaxed),
            "odom": s.inputs.odoms.load(Ordering::Relaxed),
            "images": s.inputs.images.load(Ordering::Relaxed),
            "goals": s.inputs.goals.load(Ordering::Relaxed),
            "dropped": s.inputs.dropped.load(Ordering::Relaxed),
        },
        "conflicts": s.inputs.conflicts.to_json(),
        "control": {
            "cycles": s.control.cycles.load(Ordering::Relaxed),
            "missed_periods": s.control.missed.load(Ordering::Relaxed),
            "period_error_us": period,
            "step_us": s.control.step_time.summary(),
        },
        "cmd_vel_published": s.cmd_vel.published.load(Ordering::Relaxed),
        "cmd_vel_idle": s.cmd_vel.idle.load(Ordering::Relaxed),
        "scan_to_cmd_vel_us": latency,
        "reference": reference_json(s.reference),
        "queries": s.reference.map(|r| serde_json::json!({
            "sent": r.queries.load(Ordering::Relaxed),
            "answered": r.answers.load(Ordering::Relaxed),
            "failed": r.failures.load(Ordering::Relaxed),
        })),
        // {state, file, error, retries, retry_in_s, written, dropped, failed, files}
        "recording": s.recording.map(convoi_bag::RecorderStats::status),
        "live": s.live.map(live_json),
    })
}

/// The live view's viewers, each with what it holds and what it lost
/// (`convoi_live::VIEWER_QUEUE_BYTES` a viewer at most), and the
/// connections refused at the viewer cap.
fn live_json(live: &convoi_live::LiveServer) -> serde_json::Value {
    let viewers: Vec<serde_json::Value> = live
        .viewers()
        .iter()
        .map(|v| {
            serde_json::json!({
                "peer": v.peer.to_string(),
                "subprotocol": v.subprotocol,
                "subscriptions": v.subscriptions,
                "queued_bytes": v.queued_bytes,
                "sent": v.sent_messages,
                "dropped": v.dropped_messages,
                "dropped_bytes": v.dropped_bytes,
            })
        })
        .collect();
    serde_json::json!({
        "viewers": viewers,
        "refused_connections": live.refused_connections(),
    })
}

/// Whether the robot follows a reference path, and why not.
fn reference_json(stats: Option<&ReferenceStats>) -> serde_json::Value {
    let (following, why) = match stats {
        None => (false, Some("plain DWA mode".to_owned())),
        Some(r) if r.following.load(Ordering::Relaxed) => (true, None),
        Some(r) => (
            false,
            Some(
                r.not_following
                    .load_full()
                    .map_or_else(|| "starting".to_owned(), |w| w.as_ref().clone()),
            ),
        ),
    };
    serde_json::json!({"following": following, "why": why})
}

/// One line for systemd's STATUS=.
pub fn status_line(json: &serde_json::Value) -> String {
    let context = json["context"]["context"].as_str().unwrap_or("-");
    format!(
        "{}: {}, v {:.2} m/s, context {context}",
        json["mode"].as_str().unwrap_or("?"),
        json["state"].as_str().unwrap_or("?"),
        json["cmd_vel"]["v"].as_f64().unwrap_or(0.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_says_whether_a_reference_path_is_followed_and_why_not() {
        assert_eq!(
            reference_json(None),
            serde_json::json!({"following": false, "why": "plain DWA mode"})
        );
        let stats = ReferenceStats::default();
        assert_eq!(
            reference_json(Some(&stats)),
            serde_json::json!({"following": false, "why": "starting"})
        );
        stats.not_following.store(Some(std::sync::Arc::new(
            "the path lay behind the robot: asking again".to_owned(),
        )));
        assert_eq!(
            reference_json(Some(&stats))["why"],
            "the path lay behind the robot: asking again"
        );
        stats.following.store(true, Ordering::Relaxed);
        stats.not_following.store(None);
        assert_eq!(
            reference_json(Some(&stats)),
            serde_json::json!({"following": true, "why": null})
        );
    }
}
