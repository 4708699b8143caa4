//! The one loop around the reference task, the same on the robot, in the
//! simulator and in a replay: it ticks the task every [`TICK_PERIOD`], holds
//! the one query in flight, asks the [`Answerer`], abandons a query past
//! its deadline, delivers the answer at a [`Stamp`], and drains what the
//! task decided (decision records, a changed path) into the side's
//! [`Sink`]: published on the robot, recorded and collected in the
//! simulator, written and compared in a replay.
//!
//! The side owns only its clock and its inputs: as its clock advances it
//! calls [`Driver::tick`], [`Driver::deliver`] and [`Driver::publish`], in
//! that order at one time (a replay delivers an answer due at the same time
//! as a control step after that time's tick, as the simulator does).

use super::answerer::{Answer, AnswerError, Answerer, PendingAnswer};
use super::decisions::DecisionRecord;
use super::perception::Perception;
use super::reference_task::{QueryRequest, ReferenceTask};
use super::slots::InputSlots;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use std::time::Duration;

/// Nanoseconds between ticks of the reference task (0.5 s): how often it
/// looks at the newest image, on every side.
pub const TICK_PERIOD: Stamp = Stamp(500_000_000);

/// What the driver reports as it goes; each side provides one. Every method
/// has a default that does nothing.
pub trait Sink {
    /// A query was sent at `now` (its marked image, for publishing).
    fn query(&mut self, _now: Stamp, _request: &QueryRequest) {}
    /// The answer to `request` reached the task at `now`; `path` is the
    /// path it became (`None`: it failed, or was unusable).
    fn answered(
        &mut self,
        _now: Stamp,
        _request: &QueryRequest,
        _answer: &Answer,
        _path: Option<&ReferencePath>,
    ) {
    }
    /// The query was abandoned at `now`, past its deadline.
    fn abandoned(&mut self, _now: Stamp, _request: &QueryRequest) {}
    /// One decision of the task, in order.
    fn decision(&mut self, _record: &DecisionRecord) {}
    /// The reference path changed (an answer, an extrapolated point) at
    /// `now`; a dropped path is not reported.
    fn path(&mut self, _now: Stamp, _points: &[(f64, f64)]) {}
}

/// A sink that keeps nothing.
pub struct NoSink;

impl Sink for NoSink {}

struct InFlight {
    request: QueryRequest,
    answer: PendingAnswer,
}

/// The reference task with its clock, its query in flight and its outputs.
pub struct Driver {
    task: ReferenceTask,
    query_deadline: Stamp,
    next_tick: Option<Stamp>,
    in_flight: Option<InFlight>,
    published_path: Option<Vec<(f64, f64)>>,
}

impl Driver {
    /// Drives `task`; a query without an answer after `query_deadline` is
    /// abandoned as a failure (and retried).
    pub fn new(task: ReferenceTask, query_deadline: Duration) -> Self {
        Self {
            task,
            query_deadline: Stamp::from_secs_f64(query_deadline.as_secs_f64()),
            next_tick: None,
            in_flight: None,
            published_path: None,
        }
    }

    /// The task (its path, and why it is not following one, for the status).
    pub fn task(&self) -> &ReferenceTask {
        &self.task
    }

    /// Whether a query is waiting for its answer.
    pub fn query_in_flight(&self) -> bool {
        self.in_flight.is_some()
    }

    /// Whether a tick is due at `now`.
    pub fn tick_due(&self, now: Stamp) -> bool {
        self.next_tick.is_none_or(|t| now >= t)
    }

    /// When a tick is due at `now`: abandons a query past its deadline,
    /// ticks the task on the newest inputs, and asks `answerer` the query it
    /// hands back. The next tick is due a [`TICK_PERIOD`] after this one's
    /// due time (or after `now`, when the side fell more than a period
    /// behind: ticks are not made up in a burst).
    pub fn tick(
        &mut self,
        now: Stamp,
        slots: &InputSlots,
        perception: &mut dyn Perception,
        answerer: &mut dyn Answerer,
        sink: &mut dyn Sink,
    ) {
        if !self.tick_due(now) {
            return;
        }
        let next = self
            .next_tick
            .unwrap_or(now)
            .0
            .saturating_add(TICK_PERIOD.0);
        self.next_tick = Some(Stamp(if next > now.0 {
            next
        } else {
            now.0.saturating_add(TICK_PERIOD.0)
        }));
        if let Some(f) = self
            .in_flight
            .take_if(|f| now.0.saturating_sub(f.request.sent_at.0) >= self.query_deadline.0)
        {
            self.task.on_abandoned(
                now,
                &f.request,
                AnswerError::deadline(self.query_deadline.as_secs_f64()),
            );
            sink.abandoned(now, &f.request);
        }
        if let Some(request) = self
            .task
            .tick(now, slots, perception, self.in_flight.is_some())
        {
            let answer = answerer.ask(&request, now);
            sink.query(now, &request);
            self.in_flight = Some(InFlight { request, answer });
        }
    }

    /// Delivers the answer in flight if it is due at `now` (or has arrived).
    pub fn deliver(&mut self, now: Stamp, slots: &InputSlots, sink: &mut dyn Sink) {
        let Some(f) = self.in_flight.as_mut() else {
            return;
        };
        let Some(answer) = f.answer.take_due(now) else {
            return;
        };
        let Some(f) = self.in_flight.take() else {
            return;
        };
        let path = self.task.on_answer(now, &f.request, answer.clone(), slots);
        sink.answered(now, &f.request, &answer, path);
    }

    /// Hands the task's decisions since the last call to `sink`, and the
    /// path when it changed.
    pub fn publish(&mut self, now: Stamp, sink: &mut dyn Sink) {
        for r in self.task.take_records() {
            sink.decision(&r);
        }
        let path = self.task.path().map(|p| &p.points);
        if path != self.published_path.as_ref() {
            if let Some(points) = path {
                sink.path(now, points);
            }
            self.published_path = path.cloned();
        }
    }

    /// How far `now` has run ahead of the wall clock since a real VLM was
    /// asked (zero otherwise): a simulator that must not outrun its VLM waits this.
    pub fn wall_lead(&self, now: Stamp) -> Duration {
        self.in_flight
            .as_ref()
            .map_or(Duration::ZERO, |f| f.answer.wall_lead(now))
    }

    /// Waits (at most the query deadline) for a real VLM's answer in flight
    /// and makes it due after the time it took: a replay in lockstep.
    pub fn wait_for_answer(&mut self) {
        let deadline = Duration::from_secs_f64(self.query_deadline.as_secs_f64());
        if let Some(f) = self.in_flight.take() {
            self.in_flight = Some(InFlight {
                request: f.request,
                answer: f.answer.wait(deadline),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::answerer::AnswerErrorKind;
    use crate::pipeline::decisions::Reply;
    use crate::pipeline::reference_task::TaskOptions;
    use crate::pipeline::test_support::{PavedIs, shipped_turtlebot, stand_in_corridor};
    use convoi_core::config::Catalogue;
    use convoi_core::frames::Pose2;

    /// Answers marker 1 after `latency` ns, or never.
    struct After(Option<i64>);

    impl Answerer for After {
        fn ask(&mut self, _request: &QueryRequest, now: Stamp) -> PendingAnswer {
            match self.0 {
                Some(ns) => PendingAnswer::Due {
                    at: Stamp(now.0 + ns),
                    answer: Ok(Reply::stand_in(vec![1], "test")),
                },
                None => PendingAnswer::Never,
            }
        }
    }

    /// Collects what the driver reports.
    #[derive(Default)]
    struct Collect {
        queries: Vec<Stamp>,
        answered: Vec<(Stamp, bool)>,
        abandoned: Vec<Stamp>,
        records: Vec<DecisionRecord>,
        paths: usize,
    }

    impl Sink for Collect {
        fn query(&mut self, now: Stamp, _request: &QueryRequest) {
            self.queries.push(now);
        }
        fn answered(
            &mut self,
            now: Stamp,
            _request: &QueryRequest,
            _answer: &Answer,
            path: Option<&ReferencePath>,
        ) {
            self.answered.push((now, path.is_some()));
        }
        fn abandoned(&mut self, now: Stamp, _request: &QueryRequest) {
            self.abandoned.push(now);
        }
        fn decision(&mut self, record: &DecisionRecord) {
            self.records.push(record.clone());
        }
        fn path(&mut self, _now: Stamp, _points: &[(f64, f64)]) {
            self.paths += 1;
        }
    }

    /// Steps a driver every 100 ms for `seconds` with the robot standing in
    /// a corridor (goal 30 m ahead), answered by `answerer`.
    fn run(answerer: &mut dyn Answerer, deadline: Duration, seconds: i64) -> Collect {
        let platform = shipped_turtlebot();
        let task = ReferenceTask::new(&platform, &Catalogue::default(), TaskOptions::default())
            .expect("the shipped camera has a homography");
        let mut driver = Driver::new(task, deadline);
        let slots = InputSlots::default();
        slots.put_goal(Stamp::ZERO, (30.0, 0.0));
        let mut sink = Collect::default();
        for k in 0..=seconds * 10 {
            let now = Stamp(k * 100_000_000);
            stand_in_corridor(&slots, &platform, now, Pose2::default());
            driver.tick(now, &slots, &mut PavedIs(true), answerer, &mut sink);
            driver.deliver(now, &slots, &mut sink);
            driver.publish(now, &mut sink);
        }
        sink
    }

    #[test]
    fn an_answer_due_at_a_tick_is_delivered_after_that_tick_at_its_own_stamp() {
        let sink = run(&mut After(Some(5_000_000_000)), Duration::from_secs(60), 5);
        // One query at the first tick; none while it is in flight.
        assert_eq!(sink.queries, vec![Stamp::ZERO], "{:#?}", sink.records);
        // Its answer reaches the task at exactly 5 s, and becomes the path.
        assert_eq!(sink.answered, vec![(Stamp(5_000_000_000), true)]);
        assert!(sink.paths >= 1);
        let answer_t = sink.records.iter().find_map(|r| match r {
            DecisionRecord::Answer { t, latency, .. } => Some((*t, *latency)),
            _ => None,
        });
        assert_eq!(answer_t, Some((5.0, 5.0)));
    }

    #[test]
    fn a_query_never_answered_is_abandoned_at_its_deadline_and_asked_again() {
        let sink = run(&mut After(None), Duration::from_secs(2), 4);
        // Abandoned on the first tick at or after 2 s; the retry (1 s
        // later) is the next query.
        assert_eq!(sink.abandoned, vec![Stamp(2_000_000_000)]);
        assert_eq!(sink.queries, vec![Stamp::ZERO, Stamp(3_000_000_000)]);
        assert!(sink.answered.is_empty());
        let failure = sink.records.iter().find_map(|r| match r {
            DecisionRecord::Failure { t, error, .. } => Some((*t, error.clone())),
            _ => None,
        });
        assert_eq!(
            failure,
            Some((2.0, AnswerError::deadline(2.0).message)),
            "{:#?}",
            sink.records
        );
        assert_eq!(AnswerError::deadline(2.0).kind, AnswerErrorKind::Deadline);
    }

    #[test]
    fn ticks_keep_their_period_and_are_not_made_up_in_a_burst() {
        let platform = shipped_turtlebot();
        let task = ReferenceTask::new(&platform, &Catalogue::default(), TaskOptions::default())
            .expect("a homography");
        let mut driver = Driver::new(task, Duration::from_secs(60));
        let slots = InputSlots::default();
        let mut ticks = Vec::new();
        // Every 100 ms for 2 s, then a stall of 3 s (CLIP slow, say), then on.
        let times = (0..=20).chain(50..=60).map(|k| Stamp(k * 100_000_000));
        for now in times {
            if driver.tick_due(now) {
                ticks.push(now.0 / 100_000_000);
            }
            driver.tick(
                now,
                &slots,
                &mut PavedIs(true),
                &mut After(None),
                &mut NoSink,
            );
        }
        assert_eq!(ticks, vec![0, 5, 10, 15, 20, 50, 55, 60]);
    }
}
