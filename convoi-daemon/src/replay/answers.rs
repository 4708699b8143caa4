//! Who answers a replay's queries: the recording (its reference paths as
//! they were: deterministic), the configured VLM providers over HTTP (live),
//! or the ground-truth annotator on the simulator's world rebuilt from a
//! simulated recording (a stand-in) — each as the pipeline's [`Answerer`].

use crate::pipeline::answerer::{AnswerError, AnswerErrorKind, Answerer, PendingAnswer};
use crate::pipeline::http_vlm::HttpVlm;
use crate::pipeline::reference_task::QueryRequest;
use crate::stand_in::{SimPerception, annotator_answer};
use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_core::time::Stamp;
use convoi_sim::{Annotator, Scenario, SimOptions, World};
use std::time::Duration;

/// Where a replay's VLM answers come from.
pub enum ReplayVlm {
    /// The recorded reference paths drive the control step (no query is made).
    Recorded,
    /// The configured providers answer queries made on the recorded images.
    Live {
        /// The providers.
        vlm: HttpVlm,
        /// A query with no answer after this long fails.
        deadline: Duration,
    },
    /// The ground-truth annotator answers, on the world of the simulated run
    /// the recording is of (its scenario and seed, the robot at the recorded
    /// true pose). A stand-in: only for simulator recordings.
    Annotator(Box<AnnotatorWorld>),
}

impl ReplayVlm {
    /// How summaries name it.
    pub fn name(&self) -> &'static str {
        match self {
            ReplayVlm::Recorded => "recorded",
            ReplayVlm::Live { .. } => "live",
            ReplayVlm::Annotator(_) => "annotator",
        }
    }

    /// How long a query may wait for its answer.
    pub fn deadline(&self) -> Duration {
        match self {
            ReplayVlm::Live { deadline, .. } => *deadline,
            // The stand-ins answer after a set latency; the task's usual deadline.
            ReplayVlm::Recorded | ReplayVlm::Annotator(_) => Duration::from_secs(60),
        }
    }

    /// Whether its answers come over the network (the replay then waits for each).
    pub fn is_live(&self) -> bool {
        matches!(self, ReplayVlm::Live { .. })
    }
}

/// The replay's answers: the live providers are asked (and the replay
/// waits, [`Driver::wait_for_answer`](crate::pipeline::driver::Driver::wait_for_answer));
/// the annotator decides on the world at the recorded true pose and its
/// answer is due after its simulated latency.
impl Answerer for ReplayVlm {
    fn ask(&mut self, req: &QueryRequest, now: Stamp) -> PendingAnswer {
        match self {
            ReplayVlm::Recorded => PendingAnswer::Due {
                at: now,
                answer: Err(AnswerError::new(
                    AnswerErrorKind::NotAsked,
                    "no VLM in a recorded replay",
                )),
            },
            ReplayVlm::Live { vlm, .. } => Answerer::ask(vlm, req, now),
            ReplayVlm::Annotator(w) => w.answerer().ask(req, now),
        }
    }
}

/// The ground-truth annotator on the rebuilt world: it decides at the
/// recorded true pose, and its answer is due after its simulated latency.
pub struct AnnotatorAnswerer<'a> {
    annotator: &'a Annotator,
    world: &'a World,
}

impl Answerer for AnnotatorAnswerer<'_> {
    fn ask(&mut self, req: &QueryRequest, now: Stamp) -> PendingAnswer {
        let numbers =
            self.annotator
                .answer(self.world.rules(), &req.table, self.world.robot_pose());
        let latency = Stamp::from_secs_f64(self.annotator.latency().max(0.0));
        PendingAnswer::Due {
            at: Stamp(now.0.saturating_add(latency.0)),
            answer: annotator_answer(numbers),
        }
    }
}

/// The simulator's world of a recorded simulated run, kept in step with
/// the recording: its people move with the recording's clock and the robot
/// is where the recorded ground truth says.
pub struct AnnotatorWorld {
    /// The world.
    pub world: World,
    annotator: Annotator,
    dt: f64,
}

impl AnnotatorWorld {
    /// The world of `scenario` with `seed` for `platform`, its camera
    /// rendered at `render_scale` (as the recorded run's); answers after `latency` s.
    pub fn new(
        scenario: Scenario,
        seed: u64,
        platform: &PlatformConfig,
        render_scale: f64,
        latency: f64,
    ) -> Self {
        let mut platform = platform.clone();
        convoi_sim::scale_camera(&mut platform, render_scale);
        Self {
            world: World::new(
                scenario,
                &platform,
                SimOptions {
                    seed,
                    ..SimOptions::default()
                },
            ),
            annotator: Annotator::new(latency),
            dt: 1.0 / platform.planner.rate_hz,
        }
    }

    /// The annotator answering on this world.
    pub fn answerer(&self) -> AnnotatorAnswerer<'_> {
        AnnotatorAnswerer {
            annotator: &self.annotator,
            world: &self.world,
        }
    }

    /// The world's ground truth as context and pavement (without CLIP).
    pub fn perception(&self) -> SimPerception<'_> {
        SimPerception { world: &self.world }
    }

    /// Moves the world's clock to `t` (sim seconds) and the robot to `truth`.
    pub fn follow(&mut self, t: f64, truth: Pose2) {
        // The world steps as the simulator did (its clock a sum of steps);
        // bounded: at most a day of steps per call.
        for _ in 0..(86_400.0 / self.dt) as usize {
            if self.world.time() + 0.5 * self.dt > t {
                break;
            }
            self.world.set_robot_pose(truth);
            self.world.step(0.0, 0.0, self.dt);
        }
        self.world.set_robot_pose(truth);
    }
}
