//! The request loop's work: answering the goal, cancel and result services
//! from the goal table, and what every goal change sends (results to the
//! requests that waited, the status array).

use super::goals::{AcceptRefusal, CancelCode, GoalEnd, GoalId, GoalRefusal, ResultAnswer};
use super::server::{ActionEvent, Inner, Shared};
use super::wire::{self, Wire};
use crate::msgs::RosAction;
use ros2_client::RmwRequestId;
use ros2_client::action::{
    CancelGoalResponse, GetResultResponse, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use std::time::Instant;
use tracing::{debug, info, warn};

/// Requests of each service handled per `ActionServer::process_requests`.
const BATCH: usize = 32;

fn now_ns() -> i64 {
    Time::now().to_nanos()
}

fn status_enum(code: i8) -> GoalStatusEnum {
    match code {
        1 => GoalStatusEnum::Accepted,
        2 => GoalStatusEnum::Executing,
        3 => GoalStatusEnum::Canceling,
        4 => GoalStatusEnum::Succeeded,
        5 => GoalStatusEnum::Canceled,
        6 => GoalStatusEnum::Aborted,
        _ => GoalStatusEnum::Unknown,
    }
}

impl<A: RosAction> Shared<A> {
    /// Answers what has arrived; how many requests (see `ActionServer::process_requests`).
    pub(super) fn process_requests(&self) -> usize {
        let mut inner = self.lock();
        if inner.goals.expire(Instant::now()) {
            inner.publish_status(&self.name);
        }
        let mut handled = 0;
        for _ in 0..BATCH {
            match inner.dds.receive_goal() {
                Ok(Some((req_id, request))) => {
                    handled += 1;
                    let id = wire::goal_id(request.goal_id);
                    self.new_goal(&mut inner, req_id, id, request.goal.0);
                }
                Ok(None) => break,
                Err(e) => {
                    handled += 1;
                    inner.counters.dds_errors += 1;
                    warn!(action = %self.name, "unreadable goal request: {e:?}");
                }
            }
        }
        for _ in 0..BATCH {
            match inner.dds.receive_cancel_request() {
                Ok(Some((req_id, request))) => {
                    handled += 1;
                    match wire::cancel_target(&request) {
                        Ok((id, stamp)) => self.cancel(&mut inner, req_id, id, stamp),
                        Err(e) => {
                            inner.counters.dds_errors += 1;
                            warn!(action = %self.name, "unreadable cancel request: {e}");
                        }
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    handled += 1;
                    inner.counters.dds_errors += 1;
                    warn!(action = %self.name, "unreadable cancel request: {e:?}");
                }
            }
        }
        for _ in 0..BATCH {
            match inner.dds.receive_result_request() {
                Ok(Some((req_id, request))) => {
                    handled += 1;
                    let id = wire::goal_id(request.goal_id);
                    inner.result_request(&self.name, req_id, id);
                }
                Ok(None) => break,
                Err(e) => {
                    handled += 1;
                    inner.counters.dds_errors += 1;
                    warn!(action = %self.name, "unreadable result request: {e:?}");
                }
            }
        }
        handled
    }

    fn new_goal(&self, inner: &mut Inner<A>, req_id: RmwRequestId, id: GoalId, goal: A::Goal) {
        let stamp = now_ns();
        let verdict = (self.decide)(&goal).and_then(|()| {
            inner.goals.accept(id, stamp).map_err(|r| match r {
                AcceptRefusal::Duplicate => "duplicate goal id".to_string(),
                AcceptRefusal::TooMany => "too many active goals".to_string(),
            })
        });
        let accepted = verdict.is_ok();
        let response = SendGoalResponse {
            accepted,
            stamp: if accepted {
                wire::time(stamp)
            } else {
                Time::ZERO
            },
        };
        if let Err(e) = inner.dds.send_goal_response(req_id, response) {
            inner.counters.dds_errors += 1;
            warn!(action = %self.name, goal = %id, "goal response not sent: {e}");
        }
        match verdict {
            Err(reason) => info!(action = %self.name, goal = %id, "goal rejected: {reason}"),
            Ok(()) => {
                info!(action = %self.name, goal = %id, "goal accepted");
                inner.publish_status(&self.name);
                if inner.events.len() < self.options.event_capacity {
                    inner.events.push_back(ActionEvent::NewGoal { id, goal });
                } else {
                    inner.counters.dropped_events += 1;
                    warn!(action = %self.name, goal = %id, "event queue full: goal aborted");
                    let _ = inner.finish(&self.name, id, GoalEnd::Aborted, A::Result::default());
                }
            }
        }
    }

    fn cancel(&self, inner: &mut Inner<A>, req_id: RmwRequestId, id: GoalId, stamp: i64) {
        let outcome = inner.goals.cancel(id, stamp);
        let return_code = match outcome.code {
            CancelCode::None => CancelGoalResponseEnum::None,
            CancelCode::Rejected => CancelGoalResponseEnum::Rejected,
            CancelCode::UnknownGoal => CancelGoalResponseEnum::UnknownGoal,
            CancelCode::GoalTerminated => CancelGoalResponseEnum::GoalTerminated,
        };
        debug!(action = %self.name, goal = %id, ?return_code, "cancel request");
        let response = CancelGoalResponse {
            return_code,
            goals_canceling: outcome
                .canceling
                .iter()
                .map(|(id, stamp)| GoalInfo {
                    goal_id: wire::uuid(*id),
                    stamp: wire::time(*stamp),
                })
                .collect(),
        };
        if !outcome.canceling.is_empty() {
            inner.publish_status(&self.name);
        }
        if let Err(e) = inner.dds.send_cancel_response(req_id, response) {
            inner.counters.dds_errors += 1;
            warn!(action = %self.name, goal = %id, "cancel response not sent: {e}");
        }
        for (goal, _) in outcome.canceling {
            info!(action = %self.name, goal = %goal, "goal canceling");
            if inner.events.len() < self.options.event_capacity {
                inner
                    .events
                    .push_back(ActionEvent::CancelRequested { id: goal });
            } else {
                inner.counters.dropped_events += 1;
                warn!(action = %self.name, goal = %goal, "event queue full: goal canceled");
                let _ = inner.finish(&self.name, goal, GoalEnd::Canceled, A::Result::default());
            }
        }
    }
}

impl<A: RosAction> Inner<A> {
    /// Ends the goal, answers the result requests that waited and publishes
    /// the status array; whether DDS took all of it.
    pub(super) fn finish(
        &mut self,
        name: &str,
        id: GoalId,
        end: GoalEnd,
        result: A::Result,
    ) -> Result<bool, GoalRefusal> {
        let (code, waiting) = self.goals.finish(id, end, result.clone(), Instant::now())?;
        info!(action = %name, goal = %id, ?end, "goal ended");
        let mut sent = true;
        for req_id in waiting {
            sent &= self.send_result(name, req_id, code, result.clone());
        }
        sent &= self.publish_status(name);
        Ok(sent)
    }

    fn result_request(&mut self, name: &str, req_id: RmwRequestId, id: GoalId) {
        match self.goals.result_request(id, req_id) {
            ResultAnswer::Now(code, result) => {
                self.send_result(name, req_id, code, result);
            }
            ResultAnswer::Unknown => {
                debug!(action = %name, goal = %id, "result request for an unknown goal");
                self.send_result(name, req_id, 0, A::Result::default());
            }
            ResultAnswer::Later => {}
            ResultAnswer::Dropped => {
                self.counters.dropped_result_requests += 1;
                warn!(action = %name, goal = %id, "too many result requests: one dropped");
            }
        }
    }

    fn send_result(
        &mut self,
        name: &str,
        req_id: RmwRequestId,
        code: i8,
        result: A::Result,
    ) -> bool {
        let response = GetResultResponse {
            status: status_enum(code),
            result: Wire(result),
        };
        match self.dds.send_result(req_id, response) {
            Ok(()) => true,
            Err(e) => {
                self.counters.dds_errors += 1;
                warn!(action = %name, "result not sent: {e}");
                false
            }
        }
    }

    pub(super) fn publish_status(&mut self, name: &str) -> bool {
        let status_list = self
            .goals
            .statuses()
            .into_iter()
            .map(|(id, stamp, code)| GoalStatus {
                goal_info: GoalInfo {
                    goal_id: wire::uuid(id),
                    stamp: wire::time(stamp),
                },
                status: status_enum(code),
            })
            .collect();
        match self.dds.send_goal_statuses(GoalStatusArray { status_list }) {
            Ok(()) => true,
            Err(e) => {
                self.counters.dds_errors += 1;
                warn!(action = %name, "status not published: {e}");
                false
            }
        }
    }
}
