//! The stand-ins that answer or perceive where the real thing cannot exist
//! here, shared by the simulator and the replay of a simulated recording
//! (so neither side imports the other): the ground-truth annotator's answer
//! (a stand-in for the large VLM) and the world's ground truth as context
//! and pavement ([`world_perception`], a stand-in for CLIP). Each is named
//! a stand-in in the decision stream and every report.

pub mod world_perception;

pub use world_perception::SimPerception;

use crate::pipeline::answerer::{Answer, AnswerError, AnswerErrorKind};
use crate::pipeline::decisions::Reply;

/// How the decision stream names the ground-truth annotator's answers.
pub const ANNOTATOR: &str = "annotator (stand-in)";

/// How the decision stream names the VLM error model's answers.
pub const ERROR_MODEL: &str = "VLM error model (stand-in)";

/// The annotator's picks as an answer: the numbers, or — when it found no
/// acceptable marker — why there are none.
pub fn annotator_answer(numbers: Vec<u32>) -> Answer {
    if numbers.is_empty() {
        Err(AnswerError::new(
            AnswerErrorKind::NoAcceptableMarker,
            "the annotator found no acceptable marker",
        ))
    } else {
        Ok(Reply::stand_in(numbers, ANNOTATOR))
    }
}
