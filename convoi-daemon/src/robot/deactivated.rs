//! The daemon's last state, [`Deactivated`], and the way there,
//! [`Active::run_until_stopped`]: the status loop (and `/diagnostics` once a
//! second) until a stop, then zero twists, the tasks stopped, the recording
//! finished and the timing figures written (see [`daemon`](super::daemon)),
//! and DDS closed in the order ros2-client expects (the log's `/rosout`
//! forwarder, the publishers, then the node: [`convoi_ros::node::RosNode`]).

use super::active::Active;
use super::daemon_errors::StatsError;
use super::status::{StatusSources, status_json, status_line};
use super::{panic_stop, ros_now};
use crate::pipeline::decisions::record_decision;
use crate::pipeline::reference_task::DecisionRecord;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How often `/diagnostics` is published.
pub const DIAGNOSTICS_EVERY: Duration = Duration::from_secs(1);

/// The daemon stopped: zero twists published, the threads joined, the
/// recording finished.
#[derive(Debug)]
pub struct Deactivated {
    /// What stopped it: a signal's name, `a panic` or `--exit-after`.
    pub stopped_by: &'static str,
}

impl Deactivated {
    /// Whether a thread panicked (then the exit code says so).
    pub fn after_panic(&self) -> bool {
        panic_stop::panicked()
    }
}

impl Active {
    /// Publishes the status once per `realtime.status_interval_s` until a
    /// stop signal, a panic in any thread or `--exit-after`, then
    /// deactivates: logs `<why>: deactivating`, stops the reference loop, the
    /// control thread, the cmd_vel thread (zero twists) and the watchdog,
    /// finishes the recording, writes `--stats-out` and logs
    /// `stopped: zero velocity published`.
    pub fn run_until_stopped(mut self) -> Result<Deactivated, StatsError> {
        let started = Instant::now();
        let signal = self.status_until_stopped(started);
        self.deactivate(signal, started)
    }

    /// The status once per interval and `/diagnostics` once a second (with
    /// the log's lines when an input goes stale or the mode changes), until
    /// a signal, a panic or `--exit-after`; returns which.
    fn status_until_stopped(&mut self, started: Instant) -> &'static str {
        let stats = self.control.stats();
        let recording = self.recorder.as_ref().map(convoi_bag::Recorder::stats);
        let sources = StatusSources {
            mode: self.mode.as_str(),
            notes: &self.notes,
            slots: &self.slots,
            inputs: &self.counters,
            control: &stats,
            cmd_vel: &self.cmd_stats,
            reference: self
                .reference
                .is_some()
                .then_some(self.reference_stats.as_ref()),
            recording: recording.as_deref(),
            live: self.live.as_deref(),
        };
        let (signals, notifier, outputs, handle, diagnostics, transitions, reference) = (
            &mut self.signals,
            &self.notifier,
            &self.outputs,
            &self.handle,
            &mut self.diagnostics,
            &mut self.transitions,
            self.reference
                .is_some()
                .then_some(self.reference_stats.as_ref()),
        );
        let status_every = Duration::from_secs_f64(self.platform.realtime.status_interval_s);
        let exit_after = self.exit_after.map(Duration::from_secs_f64);
        self.runtime.block_on(async {
            let mut tick = tokio::time::interval(status_every);
            let mut diagnostics_tick = tokio::time::interval(DIAGNOSTICS_EVERY);
            diagnostics_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            let mut missed_before = 0;
            loop {
                tokio::select! {
                    name = signals.recv() => return name,
                    _ = panic_stop::wait() => return "a panic",
                    _ = diagnostics_tick.tick() => {
                        let now = ros_now();
                        let report = diagnostics.report(&sources, now, Instant::now());
                        let why = reference.and_then(|r| r.not_following.load_full());
                        let following = reference.map(|r| {
                            (r.following.load(Ordering::Relaxed), why.as_deref().map(String::as_str))
                        });
                        transitions.log(report.inputs, following);
                        outputs.diagnostics(now, report.statuses);
                    }
                    _ = tick.tick() => {
                        panic_stop::inject("main");
                        let json = status_json(&sources, ros_now());
                        let _ = notifier.send(&format!("STATUS={}", status_line(&json)));
                        outputs.status(ros_now(), json.to_string());
                        // Overruns go into the decision stream as they happen.
                        let missed = stats.missed.load(Ordering::Relaxed);
                        if missed > missed_before && let Some(h) = handle {
                            record_decision(h, &DecisionRecord::Overrun {
                                t: ros_now().as_secs_f64(),
                                missed: missed - missed_before,
                                total_missed: missed,
                                worst_period_error_us: stats.period_error.summary().max_us as u64,
                            });
                        }
                        missed_before = missed;
                        if exit_after.is_some_and(|d| started.elapsed() >= d) {
                            return "--exit-after";
                        }
                    }
                }
            }
        })
    }

    /// Zero twists, the threads stopped in order, the recording finished,
    /// the timing figures written.
    fn deactivate(self, signal: &'static str, started: Instant) -> Result<Deactivated, StatsError> {
        tracing::info!("{signal}: deactivating");
        let _ = self.notifier.send("STOPPING=1");
        self.stop.store(true, Ordering::Relaxed);
        // The goal in force ends as canceled (an action client gets its result).
        self.goals
            .send(super::goals::GoalCommand::Cancel { ticket: None });
        if let Some(r) = self.reference {
            r.stop();
        }
        let stats = self.control.stats();
        drop(self.control);
        self.cmd_vel.stop();
        if let Some(w) = self.watchdog {
            let _ = w.join();
        }
        if let Some(r) = self.recorder {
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
        let written = match &self.stats_out {
            Some(path) => write_stats(
                path,
                &serde_json::json!({
                    "seconds": started.elapsed().as_secs_f64(),
                    "rate_hz": self.platform.planner.rate_hz,
                    "sched_fifo": matches!(self.granted.fifo, Some(Ok(_))),
                    "memory_locked": self.memory.is_ok(),
                    "cycles": stats.cycles.load(Ordering::Relaxed),
                    "missed_periods": stats.missed.load(Ordering::Relaxed),
                    "period_error_us": stats.period_error.summary(),
                    "step_us": stats.step_time.summary(),
                    "scan_to_cmd_vel_us": self.cmd_stats.latency.summary(),
                    "cmd_vel_published": self.cmd_stats.published.load(Ordering::Relaxed),
                    "queries": self.reference_stats.queries.load(Ordering::Relaxed),
                    "answers": self.reference_stats.answers.load(Ordering::Relaxed),
                }),
            ),
            None => Ok(()),
        };
        if written.is_ok() {
            tracing::info!("stopped: zero velocity published");
        }
        // What is left goes in the reverse of the order it was opened in:
        // the log's forwarder (the lines so far published), the publishers,
        // the node (its tasks, then its spinner, then its participant), then
        // the runtime its tasks ran on.
        if let Some(r) = self.rosout {
            r.finish(&self.runtime, Duration::from_secs(1));
        }
        drop(self.signals);
        drop(self.outputs);
        drop(self.handle);
        drop(self.node);
        drop(self.runtime);
        drop(self.notifier);
        written?;
        Ok(Deactivated { stopped_by: signal })
    }
}

/// Writes the timing figures `--stats-out` asked for.
fn write_stats(path: &Path, figures: &serde_json::Value) -> Result<(), StatsError> {
    std::fs::write(path, serde_json::to_string_pretty(figures)?).map_err(|source| {
        StatsError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}
