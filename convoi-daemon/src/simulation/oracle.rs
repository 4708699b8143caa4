//! Who answers the simulator's queries — the ground-truth annotator, the VLM
//! error model over it, a VLM that always fails (all stand-ins), or the
//! configured providers over HTTP — as the pipeline's [`Answerer`], asked
//! on the world the image was rendered from.

use super::Method;
use super::faults::VlmFault;
use crate::pipeline::answerer::{Answer, AnswerError, AnswerErrorKind, Answerer, PendingAnswer};
use crate::pipeline::http_vlm::HttpVlm;
use crate::pipeline::reference_task::{AnswerSource, QueryRequest, Reply};
use crate::stand_in::{ERROR_MODEL, annotator_answer};
use convoi_core::frames::Pose2;
use convoi_core::time::Stamp;
use convoi_sim::{Annotator, ErrorModel, ModelQuery, World};

/// Who answers the reference-path queries in a simulated run.
#[derive(Debug, Clone)]
pub enum Oracle {
    /// The ground-truth annotator: a stand-in for a VLM that answers what a
    /// careful human would, after a simulated latency.
    Annotator(Annotator),
    /// The VLM error model (`convoi_sim::ErrorModel`), a stand-in for a VLM's
    /// mistakes: the annotator's answers with seeded unacceptable picks,
    /// numbers off the image, unusable answers and slow ones, after a drawn
    /// latency, in a profile calibrated to the paper's Table I. Its answer
    /// texts go through the real parser. Seeded by the run's seed (the
    /// world's `SimOptions::seed`), the scenario's name and the query id.
    ErrorModel {
        /// The annotator whose answers it wraps.
        annotator: Annotator,
        /// The model and its profile.
        model: ErrorModel,
    },
    /// A VLM that never gives a usable answer (for the failure test), after `latency` s.
    AlwaysFails {
        /// Sim seconds until the failure is reported.
        latency: f64,
    },
    /// The configured VLM providers over HTTP. While a query is in flight
    /// the simulation runs in real time, so the robot drives on for as long
    /// as the provider really takes.
    Vlm(HttpVlm),
}

impl Oracle {
    /// How reports name it.
    pub fn describe(&self) -> String {
        match self {
            Oracle::Annotator(a) => format!(
                "ground-truth annotator (a stand-in for the VLM, {:.1} s simulated latency)",
                a.latency()
            ),
            Oracle::ErrorModel { model, .. } => format!(
                "error model {} (a stand-in for a VLM's mistakes, calibrated to the paper's Table I) over the ground-truth annotator",
                model.profile()
            ),
            Oracle::AlwaysFails { .. } => "a VLM that always fails (test stand-in)".into(),
            Oracle::Vlm(v) => format!("the configured VLM: {}", v.describe()),
        }
    }

    /// What a table of runs answered by this oracle shows, for its heading:
    /// with the ground-truth annotator, "pipeline fidelity (annotator)" (does
    /// the robot realise what correct picks ask for); with a VLM error model
    /// or another stand-in that answers wrongly, "robustness (…)" (what wrong
    /// answers cost); with a real VLM, the method with that VLM.
    pub fn evidence(&self) -> String {
        match self {
            Oracle::Annotator(_) => "pipeline fidelity (annotator)".into(),
            Oracle::ErrorModel { model, .. } => {
                format!("robustness (error model {})", model.profile())
            }
            Oracle::AlwaysFails { .. } => format!("robustness ({})", self.describe()),
            Oracle::Vlm(_) => format!("the method with a real VLM ({})", self.describe()),
        }
    }
}

/// The oracle asked on one step of a run: the world as the image was
/// rendered from it, the method and the run's faults.
pub(super) struct Asked<'a> {
    /// Who answers.
    pub oracle: &'a mut Oracle,
    /// The method of the run (the no-CbP ablation changes the annotator's pick).
    pub method: Method,
    /// The world the image was rendered from (the robot's true pose is its capture pose).
    pub world: &'a World,
    /// The run's faults (the VLM ones change the answer).
    pub faults: &'a convoi_sim::faults::FaultPlan,
}

/// One query as the stand-ins see it.
struct Query<'a> {
    method: Method,
    world: &'a World,
    request: &'a QueryRequest,
    capture_world: Pose2,
}

impl Answerer for Asked<'_> {
    /// The stand-ins decide at once and deliver after their latency; a real
    /// VLM is asked over HTTP.
    fn ask(&mut self, req: &QueryRequest, now: Stamp) -> PendingAnswer {
        let t = now.as_secs_f64();
        let after = |seconds: f64| Stamp(now.0.saturating_add(Stamp::from_secs_f64(seconds).0));
        let due = |seconds: f64, answer| PendingAnswer::Due {
            at: after(seconds),
            answer,
        };
        let fault = super::faults::vlm_fault(self.faults, t, req.table.len());
        let slow = match fault {
            None => None,
            Some(VlmFault::Slow(s)) => Some(s),
            Some(VlmFault::Silent) => return PendingAnswer::Never,
            Some(VlmFault::Error(e)) => {
                return due(
                    FAULT_LATENCY,
                    Err(AnswerError::new(AnswerErrorKind::Injected, e)),
                );
            }
            Some(VlmFault::Text(text)) => {
                // The real parser reads what the faulty VLM said.
                let answer = convoi_vlm::parse_answer(&text, req.table.len() as u32)
                    .map_err(|e| AnswerError::new(AnswerErrorKind::Unusable, e.to_string()))
                    .map(|p| Reply::stand_in(p.numbers, "faulty VLM (simulated fault)"));
                return due(FAULT_LATENCY, answer);
            }
        };
        let q = Query {
            method: self.method,
            world: self.world,
            request: req,
            capture_world: self.world.robot_pose(),
        };
        match &mut *self.oracle {
            Oracle::Annotator(a) => {
                let numbers = if q.method == Method::NoCbp {
                    super::generic_annotator::answer_without_context(
                        a,
                        q.world,
                        &req.table,
                        q.capture_world,
                    )
                } else {
                    a.answer(q.world.rules(), &req.table, q.capture_world)
                };
                due(slow.unwrap_or(a.latency()), annotator_answer(numbers))
            }
            Oracle::ErrorModel { annotator, model } => {
                let (answer, latency) = error_model_answer(annotator, model, &q);
                due(slow.unwrap_or(latency), answer)
            }
            Oracle::AlwaysFails { latency } => due(
                *latency,
                Err(AnswerError::new(
                    AnswerErrorKind::Injected,
                    "the VLM failed (test stand-in)",
                )),
            ),
            Oracle::Vlm(vlm) => Answerer::ask(vlm, req, now),
        }
    }
}

/// The error model's answer to `q`, read by the real parser, and its latency.
fn error_model_answer(annotator: &Annotator, model: &ErrorModel, q: &Query<'_>) -> (Answer, f64) {
    let req = q.request;
    let picks = if q.method == Method::NoCbp {
        super::generic_annotator::answer_without_context(
            annotator,
            q.world,
            &req.table,
            q.capture_world,
        )
    } else {
        annotator.answer(q.world.rules(), &req.table, q.capture_world)
    };
    let m = model.answer(&ModelQuery {
        annotator,
        rules: q.world.rules(),
        family: q.world.scenario().family(),
        table: &req.table,
        pose: q.capture_world,
        picks: &picks,
        scenario: q.world.scenario().name(),
        seed: q.world.options().seed,
        id: req.id,
    });
    let profile = model.profile();
    let answer = match m.text {
        None => Err(AnswerError::new(
            AnswerErrorKind::NoAcceptableMarker,
            format!(
                "the annotator found no acceptable marker (under error model {profile}, a stand-in)"
            ),
        )),
        // The real parser reads what the stand-in said, as it would a VLM's text.
        Some(text) => match convoi_vlm::parse_answer(&text, req.table.len() as u32) {
            Ok(p) => Ok(Reply {
                numbers: p.numbers,
                source: AnswerSource {
                    provider: format!("{ERROR_MODEL}: {profile}"),
                    raw: Some(text),
                    dropped: p.dropped,
                    repeated: p.repeated,
                    ..AnswerSource::default()
                },
            }),
            Err(e) => Err(AnswerError::new(
                AnswerErrorKind::Unusable,
                format!("{e} (error model {profile}, a stand-in)"),
            )),
        },
    };
    (answer, m.latency_s)
}

/// Sim seconds a faulty VLM takes to give its faulty answer.
const FAULT_LATENCY: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;
    use convoi_core::marking::MarkerTable;
    use convoi_core::policy::QueryReason;
    use convoi_sim::{ErrorProfile, Family, SimOptions, answer_text};
    use std::sync::Arc;

    /// 3 rows × 6 columns ahead of the robot; in corridor_right the outer
    /// columns lie beyond the walls.
    fn table() -> MarkerTable {
        convoi_core::synthetic::marker_lattice(3, 6, 2.5, 2.0)
    }

    fn request(id: u64, table: &Arc<MarkerTable>) -> QueryRequest {
        QueryRequest {
            id,
            reason: QueryReason::NoPath,
            jpeg: Arc::new(Vec::new()),
            marked: Arc::new(image::RgbImage::new(1, 1)),
            table: table.clone(),
            context: "corridor".into(),
            behaviour: String::new(),
            prompt: String::new(),
            capture_pose: Pose2::new(0.0, 0.0, 0.0),
            sent_at: Stamp::ZERO,
            image: Arc::new(image::RgbImage::new(1, 1)),
            paved: Arc::new(Vec::new()),
            reask_of: None,
        }
    }

    /// The error model's texts go through the real parser: numbers off the
    /// image are dropped (an answer of nothing else is refused), unusable
    /// texts are refused, and every number that reaches the pipeline is on
    /// the image.
    #[test]
    fn error_model_answers_are_read_by_the_real_parser() {
        let scenario = convoi_sim::builtin("corridor_right")
            .and_then(Result::ok)
            .unwrap_or_else(|| panic!("corridor_right"));
        let (_, platform) =
            super::super::platform_for(Family::Corridor).unwrap_or_else(|e| panic!("{e}"));
        let world = World::new(scenario, &platform, SimOptions::with_seed(3));
        let table = Arc::new(table());
        let n = table.len() as u32;
        let annotator = Annotator::new(5.0);
        let model = ErrorModel::new(ErrorProfile::NoMmvm);
        let (mut refused, mut dropped, mut ok) = (0, 0, 0);
        for id in 1..=1500 {
            let req = request(id, &table);
            let asked = Query {
                method: Method::Convoi,
                world: &world,
                request: &req,
                capture_world: world.robot_pose(),
            };
            let (answer, latency) = error_model_answer(&annotator, &model, &asked);
            assert!(latency > 0.0 && latency.is_finite());
            match answer {
                Ok(reply) => {
                    ok += 1;
                    assert!(!reply.numbers.is_empty());
                    assert!(reply.numbers.iter().all(|&k| (1..=n).contains(&k)));
                    assert!(reply.source.dropped.iter().all(|&k| k > i64::from(n)));
                    dropped += usize::from(!reply.source.dropped.is_empty());
                    assert!(reply.source.provider.contains("stand-in"));
                }
                Err(e) => {
                    refused += 1;
                    assert!(e.message.contains("error model no-mmvm, a stand-in"), "{e}");
                }
            }
        }
        assert!(
            ok > 1300 && refused > 10 && dropped > 10,
            "{ok} {refused} {dropped}"
        );
        // An answer of numbers off the image only is refused.
        let text = answer_text(&[n + 1, n + 7]);
        assert!(convoi_vlm::parse_answer(&text, n).is_err(), "{text}");
    }

    #[test]
    fn tables_say_what_they_show() {
        assert_eq!(
            Oracle::Annotator(Annotator::new(5.0)).evidence(),
            "pipeline fidelity (annotator)"
        );
        assert_eq!(
            Oracle::ErrorModel {
                annotator: Annotator::new(5.0),
                model: ErrorModel::new(ErrorProfile::Gpt4v),
            }
            .evidence(),
            "robustness (error model gpt4v)"
        );
        assert_eq!(
            Oracle::AlwaysFails { latency: 1.0 }.evidence(),
            "robustness (a VLM that always fails (test stand-in))"
        );
        // With a real VLM: tests/demo_vlm.rs (it needs a provider).
    }

    #[test]
    fn the_error_model_is_named_a_stand_in() {
        let o = Oracle::ErrorModel {
            annotator: Annotator::default(),
            model: ErrorModel::new(ErrorProfile::Gpt4v),
        };
        let d = o.describe();
        assert!(
            d.contains("error model gpt4v")
                && d.contains("a stand-in for a VLM's mistakes")
                && d.contains("Table I")
                && d.contains("ground-truth annotator"),
            "{d}"
        );
    }
}
