//! `/diagnostics` (diagnostic_msgs/DiagnosticArray, once a second): the
//! daemon's parts, each OK, WARN or ERROR, as `rqt_robot_monitor` and
//! Foxglove's Diagnostics panel show them. Read from the same counters as
//! the status topic, with the same thresholds, so that a status that says
//! `stopped: no recent scan` comes with `convoi: scan` at WARN.
//!
//! The parts (docs/robot.md has each figure and threshold):
//! `<node>: control` (the control thread: overruns, period error,
//! SCHED_FIFO), `<node>: scan`, `<node>: odometry`, `<node>: camera` (each
//! input's age and rate), `<node>: VLM` (mode, queries, the last latency
//! and failure), `<node>: CLIP`, `<node>: recorder` (drops, disk) and
//! `<node>: live view` (viewers, drops).

use super::disk_space;
use super::status::{StatusSources, describe};
use crate::pipeline::control::{ControlStatus, StaleInput};
use convoi_core::time::Stamp;
use convoi_ros::msgs::{DiagnosticStatus, KeyValue};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Free space below which the recorder is at WARN.
pub const DISK_WARN_BYTES: u64 = 1 << 30;

/// What is fixed for the daemon's life.
#[derive(Debug, Clone)]
pub struct DiagnosticsSetup {
    /// The node's name: the prefix of every status name, and their
    /// `hardware_id` (but the inputs', which is their topic).
    pub node: String,
    /// The resolved scan, odometry and camera topics.
    pub topics: [String; 3],
    /// `planner.stale_after`: a scan or odometry older is stale.
    pub stale_after_s: f64,
    /// `ros.image_max_age_s`: an image older is not marked.
    pub image_max_age_s: f64,
    /// Whether images are subscribed (CoNVOI mode).
    pub camera_used: bool,
    /// `planner.rate_hz`.
    pub rate_hz: f64,
    /// SCHED_FIFO at this priority, or why not (`None`: not asked for).
    pub sched_fifo: Option<Result<u8, String>>,
    /// The memory lock, or why not.
    pub memory: Result<(), String>,
    /// CLIP's models, or why it is not used.
    pub clip: Result<String, String>,
    /// Where the recording goes (`None`: no recording).
    pub record_dir: Option<PathBuf>,
}

/// Counters at the last report, for rates and for what is new since.
#[derive(Debug, Clone, Copy)]
struct Snapshot {
    at: Instant,
    scans: u64,
    odoms: u64,
    images: u64,
    cycles: u64,
    missed: u64,
    failures: u64,
    answers: u64,
    recorder_dropped: u64,
    live_dropped: u64,
}

/// Whether an input is usable now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Freshness {
    /// Not subscribed (the camera in plain DWA).
    Unused,
    /// Never received.
    Never,
    /// Older than its limit (or from the future): `age` seconds.
    Stale {
        /// Its age, s (negative: from the future).
        age: f64,
    },
    /// Within its limit.
    Fresh,
}

/// One report: the statuses, and each input's freshness (scan, odometry,
/// camera) for the lines of [`super::log_transitions`].
#[derive(Debug, Clone)]
pub struct Report {
    /// The statuses, in the order of the module's text.
    pub statuses: Vec<DiagnosticStatus>,
    /// Scan, odometry, camera.
    pub inputs: [Freshness; 3],
}

/// The reports, one after the other (rates are over the time between two).
#[derive(Debug)]
pub struct Diagnostics {
    setup: DiagnosticsSetup,
    last: Option<Snapshot>,
}

fn status(
    level: u8,
    name: String,
    message: impl Into<String>,
    hardware_id: &str,
    values: Vec<KeyValue>,
) -> DiagnosticStatus {
    DiagnosticStatus {
        level,
        name,
        message: message.into(),
        hardware_id: hardware_id.to_string(),
        values,
    }
}

fn seconds(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |s| format!("{s:.3}"))
}

impl Diagnostics {
    /// Reports on the parts `setup` describes.
    pub fn new(setup: DiagnosticsSetup) -> Self {
        Self { setup, last: None }
    }

    /// What it reports on.
    pub fn setup(&self) -> &DiagnosticsSetup {
        &self.setup
    }

    fn name(&self, part: &str) -> String {
        format!("{}: {part}", self.setup.node)
    }

    /// The statuses at ROS time `now` (wall time `wall`, for the rates).
    pub fn report(&mut self, s: &StatusSources<'_>, now: Stamp, wall: Instant) -> Report {
        let recording = s.recording.map(convoi_bag::RecorderStats::status);
        let live_dropped: u64 = s
            .live
            .map(|l| l.viewers().iter().map(|v| v.dropped_messages).sum())
            .unwrap_or(0);
        let snap = Snapshot {
            at: wall,
            scans: s.inputs.scans.load(Ordering::Relaxed),
            odoms: s.inputs.odoms.load(Ordering::Relaxed),
            images: s.inputs.images.load(Ordering::Relaxed),
            cycles: s.control.cycles.load(Ordering::Relaxed),
            missed: s.control.missed.load(Ordering::Relaxed),
            failures: s
                .reference
                .map_or(0, |r| r.failures.load(Ordering::Relaxed)),
            answers: s.reference.map_or(0, |r| r.answers.load(Ordering::Relaxed)),
            recorder_dropped: recording.as_ref().map_or(0, |r| r.dropped),
            live_dropped,
        };
        let last = self.last.replace(snap);
        let since = last.map(|l| (wall.duration_since(l.at).as_secs_f64(), l));
        let rate = |now: u64, then: fn(&Snapshot) -> u64| match since {
            Some((dt, l)) if dt > 0.0 => Some(now.saturating_sub(then(&l)) as f64 / dt),
            _ => None,
        };
        let new = |now: u64, then: fn(&Snapshot) -> u64| match since {
            Some((_, l)) => now.saturating_sub(then(&l)),
            None => 0,
        };
        let step = s.cmd_vel.last.load_full();
        let control_status = step.as_deref().map(|o| o.output.status);

        let scan = self.input(
            InputPart {
                part: "scan",
                topic: 0,
                what: "scan",
                stamp: s.slots.scan.load().as_deref().map(|x| x.stamp),
                max_age: self.setup.stale_after_s,
                received: snap.scans,
                rate: rate(snap.scans, |l| l.scans),
                stops_robot: true,
                verdict: match control_status {
                    Some(ControlStatus::Stale(StaleInput::Scan)) => {
                        Some(describe(ControlStatus::Stale(StaleInput::Scan)).to_string())
                    }
                    Some(ControlStatus::BadScan(e)) => Some(e.to_string()),
                    _ => None,
                },
                used: true,
            },
            now,
        );
        let odom = self.input(
            InputPart {
                part: "odometry",
                topic: 1,
                what: "odometry",
                stamp: s.slots.odom.load().as_deref().map(|x| x.stamp),
                max_age: self.setup.stale_after_s,
                received: snap.odoms,
                rate: rate(snap.odoms, |l| l.odoms),
                stops_robot: true,
                verdict: match control_status {
                    Some(ControlStatus::Stale(StaleInput::Odometry)) => {
                        Some(describe(ControlStatus::Stale(StaleInput::Odometry)).to_string())
                    }
                    Some(ControlStatus::OdometryJump(j)) => Some(j.to_string()),
                    _ => None,
                },
                used: true,
            },
            now,
        );
        let camera = self.input(
            InputPart {
                part: "camera",
                topic: 2,
                what: "image",
                stamp: s.slots.image.load().as_deref().map(|x| x.stamp),
                max_age: self.setup.image_max_age_s,
                received: snap.images,
                rate: rate(snap.images, |l| l.images),
                stops_robot: false,
                verdict: None,
                used: self.setup.camera_used,
            },
            now,
        );
        let statuses = vec![
            self.control(
                s,
                control_status,
                snap,
                new(snap.missed, |l| l.missed),
                since.is_some() && new(snap.cycles, |l| l.cycles) == 0,
            ),
            scan.0,
            odom.0,
            camera.0,
            self.vlm(
                s,
                new(snap.failures, |l| l.failures),
                new(snap.answers, |l| l.answers),
            ),
            self.clip(s),
            self.recorder(
                recording.as_ref(),
                new(snap.recorder_dropped, |l| l.recorder_dropped),
            ),
            self.live(s, new(snap.live_dropped, |l| l.live_dropped)),
        ];
        Report {
            statuses,
            inputs: [scan.1, odom.1, camera.1],
        }
    }

    fn control(
        &self,
        s: &StatusSources<'_>,
        control_status: Option<ControlStatus>,
        snap: Snapshot,
        missed_now: u64,
        stuck: bool,
    ) -> DiagnosticStatus {
        let period = s.control.period_error.summary();
        let step = s.control.step_time.summary();
        let fifo = match &self.setup.sched_fifo {
            None => "not asked for".to_string(),
            Some(Ok(p)) => format!("granted at priority {p}"),
            Some(Err(e)) => format!("refused ({e})"),
        };
        let values = vec![
            KeyValue::new("state", control_status.map_or("starting", describe)),
            KeyValue::new("rate_hz", self.setup.rate_hz),
            KeyValue::new("cycles", snap.cycles),
            KeyValue::new("missed_periods", snap.missed),
            KeyValue::new("missed_periods_last_report", missed_now),
            KeyValue::new("period_error_p50_us", period.p50_us),
            KeyValue::new("period_error_p99_us", period.p99_us),
            KeyValue::new("period_error_max_us", period.max_us),
            KeyValue::new("step_p99_us", step.p99_us),
            KeyValue::new("sched_fifo", &fifo),
            KeyValue::new(
                "memory_lock",
                match &self.setup.memory {
                    Ok(()) => "granted".to_string(),
                    Err(e) => format!("not granted: {e}"),
                },
            ),
        ];
        let (level, message) = if stuck {
            (
                DiagnosticStatus::ERROR,
                "the control thread ran no period since the last report".to_string(),
            )
        } else if missed_now > 0 {
            (
                DiagnosticStatus::WARN,
                format!("{missed_now} missed period(s) since the last report"),
            )
        } else if matches!(self.setup.sched_fifo, Some(Err(_))) {
            (DiagnosticStatus::WARN, format!("SCHED_FIFO {fifo}"))
        } else {
            (
                DiagnosticStatus::OK,
                match &self.setup.sched_fifo {
                    Some(Ok(p)) => format!("{:.0} Hz, SCHED_FIFO priority {p}", self.setup.rate_hz),
                    _ => format!("{:.0} Hz, SCHED_FIFO not asked for", self.setup.rate_hz),
                },
            )
        };
        status(
            level,
            self.name("control"),
            message,
            &self.setup.node,
            values,
        )
    }

    fn input(&self, p: InputPart, now: Stamp) -> (DiagnosticStatus, Freshness) {
        let topic = &self.setup.topics[p.topic];
        let age = p.stamp.map(|t| now.seconds_since(t));
        let freshness = if !p.used {
            Freshness::Unused
        } else {
            match p.stamp {
                None => Freshness::Never,
                Some(t) if t.is_fresh_at(now, p.max_age) => Freshness::Fresh,
                Some(t) => Freshness::Stale {
                    age: now.seconds_since(t),
                },
            }
        };
        let rate = p.rate.map(|r| (r * 10.0).round() / 10.0);
        let values = vec![
            KeyValue::new("topic", topic),
            KeyValue::new("age_s", seconds(age)),
            KeyValue::new("max_age_s", p.max_age),
            KeyValue::new(
                "rate_hz",
                rate.map_or_else(|| "-".to_string(), |r| format!("{r:.1}")),
            ),
            KeyValue::new("received", p.received),
        ];
        let consequence = if p.stops_robot {
            "; the robot is stopped"
        } else {
            "; no VLM queries"
        };
        let (level, message) = match (freshness, &p.verdict) {
            (Freshness::Unused, _) => (
                DiagnosticStatus::OK,
                format!("not subscribed (plain DWA uses no {})", p.what),
            ),
            (Freshness::Never, _) => (
                DiagnosticStatus::WARN,
                format!("no {} received yet{consequence}", p.what),
            ),
            (Freshness::Stale { age }, _) if age < 0.0 => (
                DiagnosticStatus::WARN,
                format!(
                    "stale: the newest {} is stamped {:.1} s in the future{consequence}",
                    p.what, -age
                ),
            ),
            (Freshness::Stale { age }, _) => (
                DiagnosticStatus::WARN,
                format!(
                    "stale: no {} for {age:.1} s (limit {} s){consequence}",
                    p.what, p.max_age
                ),
            ),
            (Freshness::Fresh, Some(why)) => (DiagnosticStatus::WARN, why.clone()),
            (Freshness::Fresh, None) => (
                DiagnosticStatus::OK,
                match rate {
                    Some(r) => format!("{r:.1} Hz"),
                    None => "receiving".to_string(),
                },
            ),
        };
        (
            status(level, self.name(p.part), message, topic, values),
            freshness,
        )
    }

    fn vlm(&self, s: &StatusSources<'_>, new_failures: u64, new_answers: u64) -> DiagnosticStatus {
        let mut values = vec![KeyValue::new("mode", s.mode)];
        let Some(r) = s.reference else {
            let why: Vec<&str> = s
                .notes
                .iter()
                .map(String::as_str)
                .filter(|n| !n.starts_with("context detection:"))
                .collect();
            values.push(KeyValue::new("why", why.join("; ")));
            return status(
                DiagnosticStatus::WARN,
                self.name("VLM"),
                format!("plain DWA, no reference paths: {}", why.join("; ")),
                &self.setup.node,
                values,
            );
        };
        let following = r.following.load(Ordering::Relaxed);
        let why_not = r.not_following.load_full();
        let failure = r.last_failure.load_full();
        values.extend([
            KeyValue::new("queries", r.queries.load(Ordering::Relaxed)),
            KeyValue::new("answered", r.answers.load(Ordering::Relaxed)),
            KeyValue::new("failed", r.failures.load(Ordering::Relaxed)),
            KeyValue::new("last_latency_s", seconds(r.last_latency_s())),
            KeyValue::new(
                "last_failure",
                failure.as_deref().map_or("-", String::as_str),
            ),
            KeyValue::new("following_reference_path", following),
            KeyValue::new(
                "why_not_following",
                why_not.as_deref().map_or("-", String::as_str),
            ),
        ]);
        let (level, message) = match failure.as_deref() {
            Some(why) if new_failures > 0 || new_answers == 0 => (
                DiagnosticStatus::WARN,
                format!("the last query failed: {why}"),
            ),
            _ => (
                DiagnosticStatus::OK,
                match (r.last_latency_s(), following) {
                    (Some(l), true) => {
                        format!("following the reference path; the last answer took {l:.1} s")
                    }
                    (Some(l), false) => format!("the last answer took {l:.1} s"),
                    (None, _) => "no answer yet".to_string(),
                },
            ),
        };
        status(level, self.name("VLM"), message, &self.setup.node, values)
    }

    fn clip(&self, s: &StatusSources<'_>) -> DiagnosticStatus {
        let context = s
            .reference
            .and_then(|r| r.context.load_full())
            .and_then(|c| serde_json::from_str::<serde_json::Value>(&c).ok());
        let name = context
            .as_ref()
            .and_then(|c| c["context"].as_str())
            .unwrap_or("-")
            .to_string();
        match &self.setup.clip {
            Ok(models) => status(
                DiagnosticStatus::OK,
                self.name("CLIP"),
                format!("context {name}"),
                &self.setup.node,
                vec![
                    KeyValue::new("models", models),
                    KeyValue::new("context", &name),
                ],
            ),
            Err(why) => status(
                DiagnosticStatus::WARN,
                self.name("CLIP"),
                format!("not used: {why}"),
                &self.setup.node,
                vec![KeyValue::new("why", why)],
            ),
        }
    }

    fn recorder(
        &self,
        recording: Option<&convoi_bag::RecordingStatus>,
        new_drops: u64,
    ) -> DiagnosticStatus {
        let Some(r) = recording else {
            return status(
                DiagnosticStatus::OK,
                self.name("recorder"),
                "not recording",
                &self.setup.node,
                Vec::new(),
            );
        };
        let free = self.setup.record_dir.as_deref().map(disk_space::free_bytes);
        let mut values = vec![
            KeyValue::new(
                "state",
                serde_json::to_value(r.state)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_owned))
                    .unwrap_or_default(),
            ),
            KeyValue::new(
                "file",
                r.file
                    .as_deref()
                    .map_or_else(|| "-".to_string(), |f| f.display().to_string()),
            ),
            KeyValue::new("written", r.written),
            KeyValue::new("dropped", r.dropped),
            KeyValue::new("dropped_last_report", new_drops),
            KeyValue::new("failed", r.failed),
            KeyValue::new("files", r.files),
            KeyValue::new("retries", r.retries),
        ];
        if let Some(free) = &free {
            values.push(KeyValue::new(
                "disk_free_mb",
                match free {
                    Ok(b) => format!("{:.0}", *b as f64 / 1e6),
                    Err(e) => format!("unknown: {e}"),
                },
            ));
        }
        let error = r.error.as_deref().unwrap_or("a write failed");
        use convoi_bag::RecordingState as S;
        let (level, message) = match r.state {
            S::Failed => (
                DiagnosticStatus::ERROR,
                format!("recording stopped: {error}"),
            ),
            S::Retrying => (
                DiagnosticStatus::WARN,
                format!("retrying in a new file: {error}"),
            ),
            _ if new_drops > 0 => (
                DiagnosticStatus::WARN,
                format!(
                    "{new_drops} message(s) dropped since the last report (the queue was full)"
                ),
            ),
            _ => match free {
                Some(Ok(b)) if b < DISK_WARN_BYTES => (
                    DiagnosticStatus::WARN,
                    format!("{:.0} MB free on the recording's disk", b as f64 / 1e6),
                ),
                _ if r.state == S::Off => (DiagnosticStatus::OK, "live view only".to_string()),
                _ => (DiagnosticStatus::OK, "recording".to_string()),
            },
        };
        status(
            level,
            self.name("recorder"),
            message,
            &self.setup.node,
            values,
        )
    }

    fn live(&self, s: &StatusSources<'_>, new_drops: u64) -> DiagnosticStatus {
        let Some(live) = s.live else {
            return status(
                DiagnosticStatus::OK,
                self.name("live view"),
                "not served",
                &self.setup.node,
                Vec::new(),
            );
        };
        let viewers = live.viewers();
        let dropped: u64 = viewers.iter().map(|v| v.dropped_messages).sum();
        let values = vec![
            KeyValue::new("viewers", viewers.len()),
            KeyValue::new("dropped", dropped),
            KeyValue::new("dropped_last_report", new_drops),
            KeyValue::new("refused_connections", live.refused_connections()),
        ];
        let (level, message) = if new_drops > 0 {
            (
                DiagnosticStatus::WARN,
                format!("{new_drops} message(s) dropped for slow viewers since the last report"),
            )
        } else {
            (DiagnosticStatus::OK, format!("{} viewer(s)", viewers.len()))
        };
        status(
            level,
            self.name("live view"),
            message,
            &self.setup.node,
            values,
        )
    }
}

/// One input as [`Diagnostics::input`] reports it.
struct InputPart {
    part: &'static str,
    topic: usize,
    what: &'static str,
    stamp: Option<Stamp>,
    max_age: f64,
    received: u64,
    rate: Option<f64>,
    /// Whether the control step stops the robot without it.
    stops_robot: bool,
    /// What the newest control step says is wrong with it.
    verdict: Option<String>,
    used: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::realtime::{LoopStats, StepOutput};
    use crate::pipeline::slots::InputSlots;
    use crate::robot::inputs::InputCounters;
    use crate::robot::outputs::CmdVelStats;
    use crate::robot::reference_loop::ReferenceStats;
    use std::sync::Arc;

    fn setup() -> DiagnosticsSetup {
        DiagnosticsSetup {
            node: "convoi".into(),
            topics: ["/scan".into(), "/odom".into(), "/camera/image_raw".into()],
            stale_after_s: 0.5,
            image_max_age_s: 1.0,
            camera_used: false,
            rate_hz: 10.0,
            sched_fifo: Some(Ok(80)),
            memory: Ok(()),
            clip: Err("no [clip] model is configured".into()),
            record_dir: None,
        }
    }

    struct World {
        slots: InputSlots,
        inputs: InputCounters,
        control: LoopStats,
        cmd_vel: CmdVelStats,
        reference: ReferenceStats,
        notes: Vec<String>,
    }

    impl World {
        fn new() -> Self {
            Self {
                slots: InputSlots::default(),
                inputs: InputCounters::default(),
                control: LoopStats::default(),
                cmd_vel: CmdVelStats::default(),
                reference: ReferenceStats::default(),
                notes: vec!["ros.image_transport = \"none\": no camera".into()],
            }
        }

        fn sources(&self, convoi: bool) -> StatusSources<'_> {
            StatusSources {
                mode: if convoi { "convoi" } else { "dwa" },
                notes: &self.notes,
                slots: &self.slots,
                inputs: &self.inputs,
                control: &self.control,
                cmd_vel: &self.cmd_vel,
                reference: convoi.then_some(&self.reference),
                recording: None,
                live: None,
            }
        }

        fn step(&self, status: ControlStatus) {
            let mut out = StepOutput::default();
            out.output.status = status;
            self.cmd_vel.last.store(Some(Arc::new(out)));
        }

        fn scan_at(&self, t: Stamp) {
            let scan = convoi_core::scan::LaserScan {
                angle_min: 0.0,
                angle_max: 0.0,
                angle_increment: 0.01,
                time_increment: 0.0,
                scan_time: 0.1,
                range_min: 0.1,
                range_max: 10.0,
                ranges: vec![1.0],
                intensities: Vec::new(),
            };
            self.slots.put_scan(t, scan);
            self.inputs.scans.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn level_of(r: &Report, part: &str) -> (u8, String) {
        let s = r
            .statuses
            .iter()
            .find(|s| s.name == format!("convoi: {part}"))
            .unwrap_or_else(|| panic!("no {part} in {:?}", r.statuses));
        (s.level, s.message.clone())
    }

    #[test]
    fn every_part_is_named_in_order() {
        let w = World::new();
        let mut d = Diagnostics::new(setup());
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(10.0),
            Instant::now(),
        );
        let names: Vec<&str> = r.statuses.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "convoi: control",
                "convoi: scan",
                "convoi: odometry",
                "convoi: camera",
                "convoi: VLM",
                "convoi: CLIP",
                "convoi: recorder",
                "convoi: live view"
            ]
        );
        // Plain DWA: the VLM and CLIP say why at WARN; the unused camera is OK.
        assert_eq!(level_of(&r, "VLM").0, DiagnosticStatus::WARN);
        assert!(level_of(&r, "VLM").1.contains("no camera"), "{r:?}");
        assert_eq!(level_of(&r, "CLIP").0, DiagnosticStatus::WARN);
        assert_eq!(level_of(&r, "camera").0, DiagnosticStatus::OK);
        assert_eq!(r.inputs[2], Freshness::Unused);
        assert_eq!(level_of(&r, "recorder").0, DiagnosticStatus::OK);
        assert_eq!(level_of(&r, "live view").0, DiagnosticStatus::OK);
        // The inputs' hardware_id is their topic.
        assert_eq!(r.statuses[1].hardware_id, "/scan");
    }

    #[test]
    fn a_scan_that_stops_is_warn_with_the_status_and_ok_when_it_is_back() {
        let w = World::new();
        let mut d = Diagnostics::new(setup());
        let t0 = Instant::now();
        let r = d.report(&w.sources(false), Stamp::from_secs_f64(10.0), t0);
        assert_eq!(level_of(&r, "scan").0, DiagnosticStatus::WARN, "none yet");
        assert_eq!(r.inputs[0], Freshness::Never);

        w.scan_at(Stamp::from_secs_f64(10.9));
        w.step(ControlStatus::NoGoal);
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(11.0),
            t0 + std::time::Duration::from_secs(1),
        );
        assert_eq!(
            level_of(&r, "scan"),
            (DiagnosticStatus::OK, "1.0 Hz".into())
        );
        assert_eq!(r.inputs[0], Freshness::Fresh);

        // 2 s later, no new scan: stale, and the control step says so too.
        w.step(ControlStatus::Stale(StaleInput::Scan));
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(13.0),
            t0 + std::time::Duration::from_secs(3),
        );
        let (level, message) = level_of(&r, "scan");
        assert_eq!(level, DiagnosticStatus::WARN);
        assert!(
            message.starts_with("stale: no scan for 2.1 s (limit 0.5 s)"),
            "{message}"
        );
        assert!(matches!(r.inputs[0], Freshness::Stale { .. }));
        let control = &r.statuses[0];
        assert!(
            control
                .values
                .contains(&KeyValue::new("state", "stopped: no recent scan")),
            "{control:?}"
        );

        // A fresh scan the control step has not planned on yet, but found
        // unusable: WARN with the step's reason.
        w.scan_at(Stamp::from_secs_f64(13.9));
        w.step(ControlStatus::BadScan(
            convoi_core::scan::ScanError::NoReadings,
        ));
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(14.0),
            t0 + std::time::Duration::from_secs(4),
        );
        assert_eq!(level_of(&r, "scan").0, DiagnosticStatus::WARN);

        w.step(ControlStatus::NoGoal);
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(14.0),
            t0 + std::time::Duration::from_secs(5),
        );
        assert_eq!(level_of(&r, "scan").0, DiagnosticStatus::OK);
        // From the future is not fresh.
        w.scan_at(Stamp::from_secs_f64(20.0));
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(14.0),
            t0 + std::time::Duration::from_secs(6),
        );
        let (level, message) = level_of(&r, "scan");
        assert_eq!(level, DiagnosticStatus::WARN);
        assert!(message.contains("in the future"), "{message}");
    }

    #[test]
    fn missed_periods_and_a_refused_sched_fifo_are_warn_a_stuck_thread_error() {
        let w = World::new();
        let mut s = setup();
        s.sched_fifo = Some(Err("Operation not permitted".into()));
        let mut d = Diagnostics::new(s);
        let t0 = Instant::now();
        w.control.cycles.store(10, Ordering::Relaxed);
        let r = d.report(&w.sources(false), Stamp::from_secs_f64(1.0), t0);
        let (level, message) = level_of(&r, "control");
        assert_eq!(level, DiagnosticStatus::WARN);
        assert!(message.starts_with("SCHED_FIFO refused"), "{message}");

        w.control.cycles.store(20, Ordering::Relaxed);
        w.control.missed.store(2, Ordering::Relaxed);
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(2.0),
            t0 + std::time::Duration::from_secs(1),
        );
        assert_eq!(
            level_of(&r, "control"),
            (
                DiagnosticStatus::WARN,
                "2 missed period(s) since the last report".into()
            )
        );
        // No period since: the thread is stuck.
        let r = d.report(
            &w.sources(false),
            Stamp::from_secs_f64(3.0),
            t0 + std::time::Duration::from_secs(2),
        );
        assert_eq!(level_of(&r, "control").0, DiagnosticStatus::ERROR);

        let mut d = Diagnostics::new(setup());
        let r = d.report(&w.sources(false), Stamp::from_secs_f64(1.0), t0);
        assert_eq!(
            level_of(&r, "control"),
            (DiagnosticStatus::OK, "10 Hz, SCHED_FIFO priority 80".into())
        );
    }

    #[test]
    fn a_failed_query_is_warn_until_an_answer_and_the_latency_is_reported() {
        let w = World::new();
        let mut s = setup();
        s.clip = Ok("ViT-B/32".into());
        s.camera_used = true;
        let mut d = Diagnostics::new(s);
        let t0 = Instant::now();
        let r = d.report(&w.sources(true), Stamp::from_secs_f64(1.0), t0);
        assert_eq!(
            level_of(&r, "VLM"),
            (DiagnosticStatus::OK, "no answer yet".into())
        );
        assert_eq!(level_of(&r, "CLIP").0, DiagnosticStatus::OK);
        assert_eq!(level_of(&r, "camera").0, DiagnosticStatus::WARN);

        w.reference.failures.store(1, Ordering::Relaxed);
        w.reference
            .last_failure
            .store(Some(Arc::new("HTTP 503".into())));
        let r = d.report(
            &w.sources(true),
            Stamp::from_secs_f64(2.0),
            t0 + std::time::Duration::from_secs(1),
        );
        assert_eq!(
            level_of(&r, "VLM"),
            (
                DiagnosticStatus::WARN,
                "the last query failed: HTTP 503".into()
            )
        );
        w.reference.answers.store(1, Ordering::Relaxed);
        w.reference.last_failure.store(None);
        w.reference.last_latency_ms.store(4200, Ordering::Relaxed);
        w.reference.following.store(true, Ordering::Relaxed);
        let r = d.report(
            &w.sources(true),
            Stamp::from_secs_f64(3.0),
            t0 + std::time::Duration::from_secs(2),
        );
        assert_eq!(
            level_of(&r, "VLM"),
            (
                DiagnosticStatus::OK,
                "following the reference path; the last answer took 4.2 s".into()
            )
        );
        let vlm = &r.statuses[4];
        assert!(
            vlm.values
                .contains(&KeyValue::new("last_latency_s", "4.200"))
        );
    }
}
