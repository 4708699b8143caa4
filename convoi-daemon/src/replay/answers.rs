//! Who answers a replay's queries: the recording (its reference paths as
//! they were: deterministic), the configured VLM providers over HTTP (live),
//! or the ground-truth annotator on the simulator's world rebuilt from a
//! simulated recording (a stand-in).

use crate::pipeline::reference_task::{Answer, QueryRequest, Reply};
use crate::simulation::LiveVlm;
use convoi_core::config::PlatformConfig;
use convoi_core::frames::Pose2;
use convoi_sim::{Annotator, Scenario, SimOptions, World};
use std::time::{Duration, Instant};

/// How the stand-in annotator is named in the decision stream.
pub const ANNOTATOR: &str = "annotator (stand-in)";

/// Where a replay's VLM answers come from.
pub enum ReplayVlm {
    /// The recorded reference paths drive the control step (no query is made).
    Recorded,
    /// The configured providers answer queries made on the recorded images.
    Live {
        /// The providers.
        vlm: LiveVlm,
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

    /// Answers `req`: the answer and the seconds it took (the provider's
    /// real latency, or the annotator's simulated one). The replay waits.
    pub fn answer(&mut self, req: &QueryRequest) -> (Answer, f64) {
        match self {
            ReplayVlm::Recorded => (Err("no VLM in a recorded replay".into()), 0.0),
            ReplayVlm::Live { vlm, deadline } => {
                let sent = Instant::now();
                let rx = vlm.ask(&req.jpeg, req.prompt.clone(), req.table.len() as u32);
                let answer = rx.recv_timeout(*deadline).unwrap_or_else(|_| {
                    Err(format!(
                        "no answer within {:.0} s: the query is abandoned",
                        deadline.as_secs_f64()
                    ))
                });
                (answer, sent.elapsed().as_secs_f64())
            }
            ReplayVlm::Annotator(w) => {
                let numbers = w
                    .annotator
                    .answer(w.world.rules(), &req.table, w.world.robot_pose());
                let answer = if numbers.is_empty() {
                    Err("the annotator found no acceptable marker".to_string())
                } else {
                    Ok(Reply::stand_in(numbers, ANNOTATOR))
                };
                (answer, w.annotator.latency())
            }
        }
    }
}

/// Without CLIP, the world's ground truth is the context and the paved
/// check (the stand-in `convoi demo` uses).
impl crate::pipeline::perception::Perception for AnnotatorWorld {
    fn context(
        &mut self,
        image: &image::RgbImage,
    ) -> Option<crate::pipeline::perception::ContextEstimate> {
        crate::simulation::SimPerception { world: &self.world }.context(image)
    }

    fn is_paved(&mut self, image: &image::RgbImage, pixel: (f64, f64), size: u32) -> Option<bool> {
        crate::simulation::SimPerception { world: &self.world }.is_paved(image, pixel, size)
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
        crate::simulation::scale_camera(&mut platform, render_scale);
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
