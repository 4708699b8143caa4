//! The reference task on the robot: a thread that ticks it on the newest
//! image (CLIP runs here, on ONNX Runtime's own threads), sends its queries
//! to the VLM providers (HTTP on the daemon's tokio runtime), delivers the
//! answers — or, past the query deadline, a failure — and publishes what
//! was decided: the marked image, the context, the reference path.

use super::outputs::Outputs;
use crate::pipeline::decisions::DecisionRecord;
use crate::pipeline::perception::Perception;
use crate::pipeline::reference_task::{Answer, ReferenceTask};
use crate::pipeline::slots::InputSlots;
use crate::simulation::LiveVlm;
use convoi_bag::RecorderHandle;
use convoi_core::time::Stamp;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The topic of the decision stream in recordings.
pub const DECISIONS_TOPIC: &str = "/convoi/decisions";

/// The JSON Schema of a decision record (see `pipeline::decisions`).
pub const DECISION_SCHEMA: &str = include_str!("decision.schema.json");

/// Counters of the reference loop (for the status topic).
#[derive(Debug, Default)]
pub struct ReferenceStats {
    /// Queries sent.
    pub queries: AtomicU64,
    /// Answers that became a path.
    pub answers: AtomicU64,
    /// Queries that failed or timed out.
    pub failures: AtomicU64,
    /// The context last detected (JSON), for the status.
    pub context: arc_swap::ArcSwapOption<String>,
    /// Why the robot is not following a reference path
    /// ([`ReferenceTask::not_following`]); `None` while it is, or before
    /// the first round.
    pub not_following: arc_swap::ArcSwapOption<String>,
    /// Whether it is following one (false before the first round).
    pub following: AtomicBool,
}

/// How the loop runs.
pub struct ReferenceLoopConfig {
    /// Seconds between ticks of the task.
    pub tick_period: f64,
}

/// Records one decision on [`DECISIONS_TOPIC`] at its own time.
pub fn record_decision(recorder: &RecorderHandle, record: &DecisionRecord) {
    if let Ok(json) = serde_json::to_string(record) {
        recorder.json(
            DECISIONS_TOPIC,
            "convoi.Decision",
            DECISION_SCHEMA,
            record.log_time_ns(),
            json,
        );
    }
}

/// How long a query may wait for its answer: every provider's every
/// attempt at its timeout, the longest back-off, and 5 s to spare (the
/// providers' own timeouts and retries should end it sooner).
pub fn query_deadline(v: &convoi_core::config::VlmSection) -> Duration {
    let attempts = f64::from(v.max_retries + 1) * v.provider.len().max(1) as f64;
    Duration::from_secs_f64(v.timeout_s * attempts + v.retry_max_wait_s + 5.0)
}

struct InFlight {
    id: u64,
    rx: Receiver<Answer>,
}

/// The running loop.
pub struct ReferenceLoop {
    handle: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
}

impl ReferenceLoop {
    /// Starts the loop on its own thread.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        mut task: ReferenceTask,
        mut perception: Box<dyn Perception + Send>,
        vlm: LiveVlm,
        config: ReferenceLoopConfig,
        slots: Arc<InputSlots>,
        outputs: Arc<Outputs>,
        stats: Arc<ReferenceStats>,
        clock: fn() -> Stamp,
        recorder: Option<RecorderHandle>,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("convoi-reference".into())
            .spawn(move || {
                let mut in_flight: Option<InFlight> = None;
                let mut next_tick = Instant::now();
                let mut last_path: Option<Vec<(f64, f64)>> = None;
                let mut said: Option<Option<String>> = None;
                while !flag.load(Ordering::Relaxed) {
                    let now = clock();
                    if let Some(f) = &in_flight {
                        let answer = match f.rx.try_recv() {
                            Ok(a) => Some(a),
                            Err(TryRecvError::Empty) => None,
                            Err(TryRecvError::Disconnected) => {
                                Some(Err("the VLM request ended without an answer".into()))
                            }
                        };
                        if let Some(answer) = answer {
                            let id = f.id;
                            in_flight = None;
                            let ok = answer.is_ok();
                            if task
                                .on_answer(now.as_secs_f64(), id, answer, &slots)
                                .is_some()
                            {
                                stats.answers.fetch_add(1, Ordering::Relaxed);
                            } else if !ok {
                                stats.failures.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                    }
                    if Instant::now() >= next_tick {
                        next_tick += Duration::from_secs_f64(config.tick_period);
                        let request = task.tick(now.as_secs_f64(), &slots, perception.as_mut());
                        // The task abandons a query past its deadline
                        // (TaskOptions::query_deadline): so does the loop.
                        if in_flight.is_some() && !task.query_in_flight() {
                            in_flight = None;
                            stats.failures.fetch_add(1, Ordering::Relaxed);
                        }
                        if let Some(req) = request {
                            outputs.marked_image(now, req.jpeg.as_ref().clone());
                            stats.queries.fetch_add(1, Ordering::Relaxed);
                            in_flight = Some(InFlight {
                                id: req.id,
                                rx: vlm.ask(&req.jpeg, req.prompt.clone(), req.table.len() as u32),
                            });
                        }
                    }
                    // Publish (and record) what the task decided since the last round.
                    for r in task.take_records() {
                        if let Some(rec) = &recorder {
                            record_decision(rec, &r);
                        }
                        match r {
                            DecisionRecord::Context {
                                name,
                                probabilities,
                                ..
                            } => {
                                let json = serde_json::json!({
                                    "context": name,
                                    "probabilities": probabilities
                                        .iter()
                                        .map(|(n, p)| (n.clone(), serde_json::json!(p)))
                                        .collect::<serde_json::Map<_, _>>(),
                                })
                                .to_string();
                                stats.context.store(Some(Arc::new(json.clone())));
                                outputs.context(now, json);
                            }
                            DecisionRecord::Failure { error, .. } => {
                                tracing::warn!("reference path: {error}");
                            }
                            _ => {}
                        }
                    }
                    let why = task.not_following();
                    if said.as_ref().is_none_or(|s| s.as_deref() != why) {
                        stats.following.store(why.is_none(), Ordering::Relaxed);
                        stats
                            .not_following
                            .store(why.map(|w| Arc::new(w.to_owned())));
                        said = Some(why.map(str::to_owned));
                    }
                    let path = task.path().map(|p| p.points.clone());
                    if path != last_path {
                        if let Some(points) = &path {
                            outputs.path(now, points);
                        }
                        last_path = path;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            })?;
        Ok(Self {
            handle: Some(handle),
            stop,
        })
    }

    /// Ends the loop (a query in flight is abandoned).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for ReferenceLoop {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
