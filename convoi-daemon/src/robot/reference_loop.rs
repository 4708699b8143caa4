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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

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
    }

    fn answered(
        &mut self,
        _now: Stamp,
        _request: &QueryRequest,
        answer: &Answer,
        path: Option<&ReferencePath>,
    ) {
        if path.is_some() {
            self.stats.answers.fetch_add(1, Ordering::Relaxed);
        } else if answer.is_err() {
            self.stats.failures.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn abandoned(&mut self, _now: Stamp, _request: &QueryRequest) {
        self.stats.failures.fetch_add(1, Ordering::Relaxed);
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
