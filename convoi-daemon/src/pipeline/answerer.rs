//! The answerer port: whoever answers the reference task's queries. One
//! trait for all of them — the configured VLM providers over HTTP
//! ([`super::http_vlm::HttpVlm`]), the simulator's stand-ins (the
//! ground-truth annotator and the VLM error model over it) and a replay's
//! recorded or re-asked answers — so the [`driver`](super::driver) that runs
//! the task holds one query in flight and delivers its answer at a
//! [`Stamp`], whatever answers it.

use super::decisions::Reply;
use super::reference_task::QueryRequest;
use convoi_core::time::Stamp;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// What kind of failure an [`AnswerError`] is: what logging and the
/// status key on (once per kind, not once per text).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnswerErrorKind {
    /// The VLM providers failed (HTTP, timeouts, refusals, after their retries).
    Provider,
    /// An answer came but was not usable (no number on the image, a text the parser refused).
    Unusable,
    /// A stand-in found no acceptable marker to name.
    NoAcceptableMarker,
    /// The marked image could not be sent (it is not a JPEG the provider takes).
    Image,
    /// The request ended without an answer (its task or channel went away).
    Lost,
    /// No answer within the query deadline: the query was abandoned.
    Deadline,
    /// A failure injected on purpose (a simulated fault or a test stand-in).
    Injected,
    /// Nobody was asked (a replay of the recorded answers makes no query).
    NotAsked,
}

/// Why a query has no answer: a kind to key on, and the words for people
/// (the decision stream's `error`, the status, the log).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct AnswerError {
    /// What kind of failure.
    pub kind: AnswerErrorKind,
    /// What went wrong, in words.
    pub message: String,
}

impl AnswerError {
    /// A failure of `kind` saying `message`.
    pub fn new(kind: AnswerErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }

    /// The query waited `deadline` seconds without an answer.
    pub fn deadline(deadline: f64) -> Self {
        Self::new(
            AnswerErrorKind::Deadline,
            format!("no answer within {deadline:.0} s: the query is abandoned"),
        )
    }
}

/// The VLM's verdict on a query: the numbers and who gave them, or why there are none.
pub type Answer = Result<Reply, AnswerError>;

/// An answer on its way, held by the driver until it is delivered.
#[derive(Debug)]
pub enum PendingAnswer {
    /// Known now (a stand-in decides at once), delivered at `at`: after a
    /// simulated latency, or the latency a replay waited for.
    Due {
        /// When it reaches the task (pipeline clock).
        at: Stamp,
        /// The answer.
        answer: Answer,
    },
    /// An answer that never comes (a VLM that never answers): the query
    /// deadline ends it.
    Never,
    /// A real VLM's answer, whenever it comes over the network; sent at
    /// `sent` on the pipeline clock and `wall` on the wall clock.
    Arriving {
        /// Where the answer arrives.
        rx: Receiver<Answer>,
        /// Pipeline time it was sent.
        sent: Stamp,
        /// Wall-clock time it was sent.
        wall: Instant,
    },
}

impl PendingAnswer {
    /// The answer, if it is due at `now` (a [`Due`](Self::Due) one) or has
    /// arrived (an [`Arriving`](Self::Arriving) one).
    pub fn take_due(&mut self, now: Stamp) -> Option<Answer> {
        match self {
            PendingAnswer::Due { at, answer } if *at <= now => Some(answer.clone()),
            PendingAnswer::Due { .. } | PendingAnswer::Never => None,
            PendingAnswer::Arriving { rx, .. } => match rx.try_recv() {
                Ok(a) => Some(a),
                Err(TryRecvError::Empty) => None,
                Err(TryRecvError::Disconnected) => Some(Err(AnswerError::new(
                    AnswerErrorKind::Lost,
                    "the VLM request ended without an answer",
                ))),
            },
        }
    }

    /// How far the pipeline clock at `now` has run ahead of the wall clock
    /// since an arriving answer was sent (zero for the others): a simulator
    /// waits this long so a real VLM's latency is real.
    pub fn wall_lead(&self, now: Stamp) -> Duration {
        match self {
            PendingAnswer::Arriving { sent, wall, .. } => {
                Duration::from_secs_f64(now.seconds_since(*sent).max(0.0))
                    .saturating_sub(wall.elapsed())
            }
            PendingAnswer::Due { .. } | PendingAnswer::Never => Duration::ZERO,
        }
    }

    /// Waits (at most `deadline`) for an arriving answer and makes it due
    /// at `sent` plus the time it took: a replay in lockstep with its
    /// recording's clock delivers a live answer after the latency it had.
    pub fn wait(self, deadline: Duration) -> PendingAnswer {
        match self {
            PendingAnswer::Arriving { rx, sent, wall } => {
                let answer = rx
                    .recv_timeout(deadline)
                    .unwrap_or_else(|_| Err(AnswerError::deadline(deadline.as_secs_f64())));
                let took = Stamp::from_secs_f64(wall.elapsed().as_secs_f64());
                PendingAnswer::Due {
                    at: Stamp(sent.0.saturating_add(took.0)),
                    answer,
                }
            }
            other => other,
        }
    }
}

/// Whoever answers the reference task's queries.
pub trait Answerer {
    /// Starts answering `request`, sent at `now` on the pipeline clock: a
    /// stand-in decides at once and says when its answer is due; a real
    /// VLM is asked over the network. Never blocks on the network.
    fn ask(&mut self, request: &QueryRequest, now: Stamp) -> PendingAnswer;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::channel;

    #[test]
    fn a_due_answer_is_delivered_at_its_stamp_and_not_a_nanosecond_before() {
        let mut p = PendingAnswer::Due {
            at: Stamp(5_000_000_000),
            answer: Ok(Reply::stand_in(vec![1], "test")),
        };
        assert!(p.take_due(Stamp(4_999_999_999)).is_none());
        assert!(matches!(p.take_due(Stamp(5_000_000_000)), Some(Ok(_))));
        assert!(PendingAnswer::Never.take_due(Stamp(i64::MAX)).is_none());
    }

    #[test]
    fn an_arriving_answer_whose_sender_is_gone_is_a_lost_one() {
        let (tx, rx) = channel::<Answer>();
        let mut p = PendingAnswer::Arriving {
            rx,
            sent: Stamp::ZERO,
            wall: Instant::now(),
        };
        assert!(p.take_due(Stamp::ZERO).is_none());
        drop(tx);
        let e = p.take_due(Stamp::ZERO).and_then(Result::err);
        assert_eq!(e.map(|e| e.kind), Some(AnswerErrorKind::Lost));
    }

    #[test]
    fn a_waited_for_answer_is_due_after_the_time_it_took() {
        let (tx, rx) = channel::<Answer>();
        let sent = Stamp(7_000_000_000);
        let p = PendingAnswer::Arriving {
            rx,
            sent,
            wall: Instant::now(),
        };
        let _ = tx.send(Ok(Reply::stand_in(vec![2], "test")));
        match p.wait(Duration::from_secs(5)) {
            PendingAnswer::Due { at, answer } => {
                assert!(at >= sent && at.seconds_since(sent) < 5.0, "{at:?}");
                assert_eq!(answer.map(|r| r.numbers), Ok(vec![2]));
            }
            other => panic!("{other:?}"),
        }
        // Nothing comes: the deadline's failure, due after the wait.
        let (_tx, rx) = channel::<Answer>();
        let p = PendingAnswer::Arriving {
            rx,
            sent,
            wall: Instant::now(),
        };
        match p.wait(Duration::from_millis(20)) {
            PendingAnswer::Due { answer: Err(e), .. } => {
                assert_eq!(e.kind, AnswerErrorKind::Deadline);
            }
            other => panic!("{other:?}"),
        }
    }
}
