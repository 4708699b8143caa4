//! The daemon's last state, [`Deactivated`], and the way there,
//! [`Active::run_until_stopped`]: the status loop until a stop, then zero
//! twists, the tasks stopped, the recording finished and the timing figures
//! written (see [`daemon`](super::daemon)).

use super::active::Active;
use super::daemon_errors::StatsError;
use super::reference_loop::record_decision;
use super::status::{StatusSources, status_json, status_line};
use super::{panic_stop, ros_now};
use crate::pipeline::reference_task::DecisionRecord;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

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
    /// deactivates: logs `… : deactivating`, stops the reference loop, the
    /// control thread, the cmd_vel thread (zero twists) and the watchdog,
    /// finishes the recording, writes `--stats-out` and logs
    /// `stopped: zero velocity published`.
    pub fn run_until_stopped(self) -> Result<Deactivated, StatsError> {
        let Active {
            mode,
            notes,
            reference,
            reference_stats,
            watchdog,
            stop,
            granted,
            control,
            cmd_vel,
            cmd_stats,
            mut signals,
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
        } = self;
        // Status once per interval, until a signal or --exit-after.
        let stats = control.stats();
        let recording = recorder.as_ref().map(convoi_bag::Recorder::stats);
        let status_every = Duration::from_secs_f64(platform.realtime.status_interval_s);
        let exit_after = exit_after.map(Duration::from_secs_f64);
        let started = Instant::now();
        let signal = runtime.block_on(async {
            let mut tick = tokio::time::interval(status_every);
            let mut missed_before = 0;
            loop {
                tokio::select! {
                    name = signals.recv() => return name,
                    _ = panic_stop::wait() => return "a panic",
                    _ = tick.tick() => {
                        panic_stop::inject("main");
                        let json = status_json(&StatusSources {
                            mode: mode.as_str(),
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
                            return "--exit-after";
                        }
                    }
                }
            }
        });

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
        let written = match &stats_out {
            Some(path) => write_stats(
                path,
                &serde_json::json!({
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
                }),
            ),
            None => Ok(()),
        };
        if written.is_ok() {
            tracing::info!("stopped: zero velocity published");
        }
        // What is left goes in the reverse of the order it was opened in:
        // the publishers, the node, then the runtime its tasks ran on.
        drop(signals);
        drop(outputs);
        drop(handle);
        drop(node);
        drop(runtime);
        drop(notifier);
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
