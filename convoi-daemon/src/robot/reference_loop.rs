//! The reference task on the robot: a thread that runs the pipeline's
//! [`Driver`] on the wall clock — CLIP runs here, on ONNX Runtime's own
//! threads; the VLM providers' requests on the daemon's tokio runtime — and
//! the robot's [`Sink`] for what it decided: the marked image, the context
//! and the reference path published, the decisions recorded.

use super::outputs::Outputs;
use crate::pipeline::answerer::Answer;
use crate::pipeline::decisions::{DecisionRecord, record_decision};
use crate::pipeline::driver::{Driver, Sink};
use crate::pipeline::http_vlm::HttpVlm;
use crate::pipeline::perception::Perception;
use crate::pipeline::reference_task::{QueryRequest, ReferenceTask};
use crate::pipeline::slots::InputSlots;
use convoi_bag::RecorderHandle;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Counters of the reference loop (for the status topic and `/diagnostics`).
#[derive(Debug)]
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
    /// When the query in flight (or the last one) was sent, ns of ROS time.
    pub asked_at_ns: AtomicI64,
    /// How long the last answer took, ms (`u64::MAX`: none yet).
    pub last_latency_ms: AtomicU64,
    /// Why the last query failed, while the queries since have not
    /// succeeded (`None`: the last one succeeded, or none failed yet).
    pub last_failure: arc_swap::ArcSwapOption<String>,
}

impl Default for ReferenceStats {
    fn default() -> Self {
        Self {
            queries: AtomicU64::new(0),
            answers: AtomicU64::new(0),
            failures: AtomicU64::new(0),
            context: arc_swap::ArcSwapOption::empty(),
            not_following: arc_swap::ArcSwapOption::empty(),
            following: AtomicBool::new(false),
            asked_at_ns: AtomicI64::new(0),
            last_latency_ms: AtomicU64::new(u64::MAX),
            last_failure: arc_swap::ArcSwapOption::empty(),
        }
    }
}

impl ReferenceStats {
    /// How long the last answer took, s (`None`: no answer yet).
    pub fn last_latency_s(&self) -> Option<f64> {
        match self.last_latency_ms.load(Ordering::Relaxed) {
            u64::MAX => None,
            ms => Some(ms as f64 / 1000.0),
        }
    }
}

/// What the robot does with the driver's reports: the marked image, the
/// context and the path published, the decisions recorded, the counters
/// of the status kept.
struct RobotSink<'a> {
    outputs: &'a Outputs,
    stats: &'a ReferenceStats,
    recorder: Option<&'a RecorderHandle>,
}

impl Sink for RobotSink<'_> {
    fn query(&mut self, now: Stamp, request: &QueryRequest) {
        self.outputs
            .marked_image(now, request.jpeg.as_ref().clone());
        self.stats.queries.fetch_add(1, Ordering::Relaxed);
        self.stats.asked_at_ns.store(now.0, Ordering::Relaxed);
    }

    fn answered(
        &mut self,
        now: Stamp,
        _request: &QueryRequest,
        answer: &Answer,
        path: Option<&ReferencePath>,
    ) {
        let asked = Stamp(self.stats.asked_at_ns.load(Ordering::Relaxed));
        let ms = (now.seconds_since(asked).max(0.0) * 1000.0).round() as u64;
        self.stats.last_latency_ms.store(ms, Ordering::Relaxed);
        if path.is_some() {
            self.stats.answers.fetch_add(1, Ordering::Relaxed);
            self.stats.last_failure.store(None);
        } else if let Err(e) = answer {
            self.stats.failures.fetch_add(1, Ordering::Relaxed);
            self.stats
                .last_failure
                .store(Some(Arc::new(e.message.clone())));
        }
    }

    fn abandoned(&mut self, _now: Stamp, _request: &QueryRequest) {
        self.stats.failures.fetch_add(1, Ordering::Relaxed);
        self.stats.last_failure.store(Some(Arc::new(
            "no answer within the query deadline: abandoned".to_owned(),
        )));
    }

    fn decision(&mut self, record: &DecisionRecord) {
        if let Some(rec) = self.recorder {
            record_decision(rec, record);
        }
        match record {
            DecisionRecord::Context {
                t,
                name,
                probabilities,
            } => {
                let json = serde_json::json!({
                    "context": name,
                    "probabilities": probabilities
                        .iter()
                        .map(|(n, p)| (n.clone(), serde_json::json!(p)))
                        .collect::<serde_json::Map<_, _>>(),
                })
                .to_string();
                self.stats.context.store(Some(Arc::new(json.clone())));
                self.outputs.context(Stamp::from_secs_f64(*t), json);
            }
            DecisionRecord::Failure { error, .. } => {
                tracing::warn!("reference path: {error}");
            }
            _ => {}
        }
    }

    fn path(&mut self, now: Stamp, points: &[(f64, f64)]) {
        self.outputs.path(now, points);
    }
}

/// The running loop.
pub struct ReferenceLoop {
    handle: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
}

impl ReferenceLoop {
    /// Starts the loop on its own thread: the [`Driver`] on the wall clock
    /// (`clock`, ROS time), every 20 ms.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        task: ReferenceTask,
        mut perception: Box<dyn Perception + Send>,
        mut vlm: HttpVlm,
        query_deadline: Duration,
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
                let mut driver = Driver::new(task, query_deadline);
                let mut said: Option<Option<String>> = None;
                while !flag.load(Ordering::Relaxed) {
                    let mut sink = RobotSink {
                        outputs: &outputs,
                        stats: &stats,
                        recorder: recorder.as_ref(),
                    };
                    let now = clock();
                    driver.tick(now, &slots, perception.as_mut(), &mut vlm, &mut sink);
                    driver.deliver(now, &slots, &mut sink);
                    driver.publish(now, &mut sink);
                    let why = driver.task().not_following();
                    if said.as_ref().is_none_or(|s| s.as_deref() != why) {
                        stats.following.store(why.is_none(), Ordering::Relaxed);
                        stats
                            .not_following
                            .store(why.map(|w| Arc::new(w.to_owned())));
                        said = Some(why.map(str::to_owned));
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
