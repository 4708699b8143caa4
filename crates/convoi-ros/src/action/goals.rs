//! The goals of one action server and the ROS 2 action protocol's rules for
//! them (rcl_action's goal state machine and cancel policy, rclcpp_action's
//! result bookkeeping), without DDS: the server feeds it requests and the
//! daemon's commands and sends what it answers.

use std::fmt;
use std::time::{Duration, Instant};

/// A goal's id: the 16 bytes of its `unique_identifier_msgs/UUID`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct GoalId(pub [u8; 16]);

impl GoalId {
    /// The all-zero id (in a cancel request: "any goal").
    pub const ZERO: GoalId = GoalId([0; 16]);
}

impl fmt::Display for GoalId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for GoalId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "GoalId({self})")
    }
}

/// Where a goal is in the action state machine. An accepted goal executes at
/// once (rclcpp's `ACCEPT_AND_EXECUTE`, what Nav2's servers answer), so
/// `ACCEPTED` is never seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalState {
    /// `STATUS_EXECUTING` (2).
    Executing,
    /// `STATUS_CANCELING` (3): a client asked to cancel it.
    Canceling,
    /// `STATUS_SUCCEEDED` (4).
    Succeeded,
    /// `STATUS_CANCELED` (5).
    Canceled,
    /// `STATUS_ABORTED` (6).
    Aborted,
}

impl GoalState {
    /// Its `action_msgs/GoalStatus` code.
    pub fn code(self) -> i8 {
        match self {
            GoalState::Executing => 2,
            GoalState::Canceling => 3,
            GoalState::Succeeded => 4,
            GoalState::Canceled => 5,
            GoalState::Aborted => 6,
        }
    }

    /// Whether the goal has ended.
    pub fn is_terminal(self) -> bool {
        !matches!(self, GoalState::Executing | GoalState::Canceling)
    }
}

/// How a goal ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalEnd {
    /// Reached.
    Succeeded,
    /// Given up by the server (also: preempted by a newer goal, as Nav2 does).
    Aborted,
    /// Canceled on a client's request (only from `Canceling`, as rcl_action
    /// allows).
    Canceled,
}

impl GoalEnd {
    fn state(self) -> GoalState {
        match self {
            GoalEnd::Succeeded => GoalState::Succeeded,
            GoalEnd::Aborted => GoalState::Aborted,
            GoalEnd::Canceled => GoalState::Canceled,
        }
    }
}

/// How many goals, waiting result requests and finished results are kept,
/// and for how long.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalLimits {
    /// How long a finished goal's result is kept (from its end).
    pub result_timeout: Duration,
    /// Finished goals kept at most (the oldest go first).
    pub max_finished: usize,
    /// Goals executing or canceling at most; more new goals are rejected.
    pub max_active: usize,
    /// Result requests waiting on one goal at most; more are dropped.
    pub max_waiting: usize,
}

/// A cancel request's answer code (`action_msgs/srv/CancelGoal` response).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelCode {
    /// `ERROR_NONE`: the goals listed are canceling.
    None,
    /// `ERROR_REJECTED`.
    Rejected,
    /// `ERROR_UNKNOWN_GOAL_ID`.
    UnknownGoal,
    /// `ERROR_GOAL_TERMINATED`.
    GoalTerminated,
}

/// What a cancel request did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CancelOutcome {
    /// The answer code.
    pub code: CancelCode,
    /// The goals now canceling, with their acceptance stamps (ns).
    pub canceling: Vec<(GoalId, i64)>,
}

/// The answer to a result request.
#[derive(Debug, Clone, PartialEq)]
pub enum ResultAnswer<R> {
    /// The goal has ended: its status code and result.
    Now(i8, R),
    /// No such goal (or its result expired): answer `STATUS_UNKNOWN`.
    Unknown,
    /// The goal is still active: the request waits for its end.
    Later,
    /// The goal has too many waiting requests already: this one is dropped.
    Dropped,
}

/// Why a goal could not be accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AcceptRefusal {
    /// A goal with this id is known.
    Duplicate,
    /// [`GoalLimits::max_active`] goals are active.
    TooMany,
}

/// Why a goal could not be ended or given feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalRefusal {
    /// No such goal.
    Unknown,
    /// The goal is in a state that does not allow it.
    State(GoalState),
}

struct Entry<R, Q> {
    id: GoalId,
    stamp_ns: i64,
    state: GoalState,
    result: Option<R>,
    ended: Option<Instant>,
    waiting: Vec<Q>,
}

/// The goals of one server, in acceptance order. `R` is the result type,
/// `Q` the id of a result request waiting for it.
pub struct GoalTable<R, Q> {
    entries: Vec<Entry<R, Q>>,
    limits: GoalLimits,
}

impl<R: Clone, Q> GoalTable<R, Q> {
    /// No goals.
    pub fn new(limits: GoalLimits) -> Self {
        Self {
            entries: Vec::new(),
            limits,
        }
    }

    fn find(&self, id: GoalId) -> Option<&Entry<R, Q>> {
        self.entries.iter().find(|e| e.id == id)
    }

    fn find_mut(&mut self, id: GoalId) -> Option<&mut Entry<R, Q>> {
        self.entries.iter_mut().find(|e| e.id == id)
    }

    /// The goal's state, if it is known.
    pub fn state(&self, id: GoalId) -> Option<GoalState> {
        self.find(id).map(|e| e.state)
    }

    /// Accepts goal `id`, accepted at `stamp_ns` (ns since the epoch): it executes.
    pub fn accept(&mut self, id: GoalId, stamp_ns: i64) -> Result<(), AcceptRefusal> {
        if self.find(id).is_some() {
            return Err(AcceptRefusal::Duplicate);
        }
        let active = self.entries.iter().filter(|e| !e.state.is_terminal());
        if active.count() >= self.limits.max_active {
            return Err(AcceptRefusal::TooMany);
        }
        self.entries.push(Entry {
            id,
            stamp_ns,
            state: GoalState::Executing,
            result: None,
            ended: None,
            waiting: Vec::new(),
        });
        Ok(())
    }

    /// A cancel request for `goal_id` / `stamp_ns` (0: none), with
    /// rcl_action's policy: a non-zero id and zero stamp cancel that goal
    /// (`ERROR_UNKNOWN_GOAL_ID` if unknown, `ERROR_GOAL_TERMINATED` if it is
    /// not cancelable: ended, or canceling already, as rcl says); otherwise
    /// every cancelable goal accepted at or before the stamp (all if both are
    /// zero) and the goal with that id, `ERROR_NONE` even if none (rcl). The
    /// goals found go to `Canceling`: the server accepts every cancel, as
    /// Nav2's servers do.
    pub fn cancel(&mut self, goal_id: GoalId, stamp_ns: i64) -> CancelOutcome {
        let mut canceling = Vec::new();
        let code = if goal_id != GoalId::ZERO && stamp_ns == 0 {
            match self.find_mut(goal_id) {
                None => CancelCode::UnknownGoal,
                Some(e) if e.state != GoalState::Executing => CancelCode::GoalTerminated,
                Some(e) => {
                    e.state = GoalState::Canceling;
                    canceling.push((e.id, e.stamp_ns));
                    CancelCode::None
                }
            }
        } else {
            let before = if goal_id == GoalId::ZERO && stamp_ns == 0 {
                i64::MAX
            } else {
                stamp_ns
            };
            for e in &mut self.entries {
                if e.state == GoalState::Executing && (e.stamp_ns <= before || e.id == goal_id) {
                    e.state = GoalState::Canceling;
                    canceling.push((e.id, e.stamp_ns));
                }
            }
            CancelCode::None
        };
        CancelOutcome { code, canceling }
    }

    /// Whether feedback may be published for the goal (it is active).
    pub fn check_active(&self, id: GoalId) -> Result<(), GoalRefusal> {
        match self.find(id) {
            None => Err(GoalRefusal::Unknown),
            Some(e) if e.state.is_terminal() => Err(GoalRefusal::State(e.state)),
            Some(_) => Ok(()),
        }
    }

    /// Ends goal `id` with `result` at `now`: its status code and the result
    /// requests that waited for it. `Canceled` only from `Canceling`;
    /// `Succeeded` and `Aborted` from `Executing` or `Canceling` (rcl_action's
    /// transitions). Finished goals beyond [`GoalLimits::max_finished`] are
    /// forgotten, the oldest first.
    pub fn finish(
        &mut self,
        id: GoalId,
        end: GoalEnd,
        result: R,
        now: Instant,
    ) -> Result<(i8, Vec<Q>), GoalRefusal> {
        let entry = self.find_mut(id).ok_or(GoalRefusal::Unknown)?;
        let allowed = match entry.state {
            GoalState::Executing => end != GoalEnd::Canceled,
            GoalState::Canceling => true,
            _ => false,
        };
        if !allowed {
            return Err(GoalRefusal::State(entry.state));
        }
        entry.state = end.state();
        entry.result = Some(result);
        entry.ended = Some(now);
        let code = entry.state.code();
        let waiting = std::mem::take(&mut entry.waiting);
        self.trim_finished();
        Ok((code, waiting))
    }

    fn trim_finished(&mut self) {
        let finished = self.entries.iter().filter(|e| e.state.is_terminal());
        let mut excess = finished.count().saturating_sub(self.limits.max_finished);
        while excess > 0 {
            let oldest = self
                .entries
                .iter()
                .enumerate()
                .filter(|(_, e)| e.state.is_terminal())
                .min_by_key(|(_, e)| e.ended)
                .map(|(i, _)| i);
            match oldest {
                Some(i) => {
                    self.entries.remove(i);
                    excess -= 1;
                }
                None => break,
            }
        }
    }

    /// A result request `q` for goal `id` (rclcpp_action's answers: unknown
    /// goal → `STATUS_UNKNOWN` now, ended goal → its result now, active goal
    /// → when it ends).
    pub fn result_request(&mut self, id: GoalId, q: Q) -> ResultAnswer<R> {
        let max_waiting = self.limits.max_waiting;
        match self.find_mut(id) {
            None => ResultAnswer::Unknown,
            Some(e) => match &e.result {
                Some(r) if e.state.is_terminal() => ResultAnswer::Now(e.state.code(), r.clone()),
                _ if e.waiting.len() >= max_waiting => ResultAnswer::Dropped,
                _ => {
                    e.waiting.push(q);
                    ResultAnswer::Later
                }
            },
        }
    }

    /// Forgets the goals that ended [`GoalLimits::result_timeout`] or more
    /// before `now`; whether any were.
    pub fn expire(&mut self, now: Instant) -> bool {
        let timeout = self.limits.result_timeout;
        let before = self.entries.len();
        self.entries.retain(|e| match e.ended {
            Some(t) => now.saturating_duration_since(t) < timeout,
            None => true,
        });
        self.entries.len() != before
    }

    /// Every known goal: id, acceptance stamp (ns) and status code, in
    /// acceptance order (the status array).
    pub fn statuses(&self) -> Vec<(GoalId, i64, i8)> {
        self.entries
            .iter()
            .map(|e| (e.id, e.stamp_ns, e.state.code()))
            .collect()
    }

    /// The goals executing or canceling, in acceptance order.
    pub fn active(&self) -> Vec<GoalId> {
        self.entries
            .iter()
            .filter(|e| !e.state.is_terminal())
            .map(|e| e.id)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(n: u8) -> GoalId {
        GoalId([n; 16])
    }

    fn table() -> GoalTable<i32, u32> {
        GoalTable::new(GoalLimits {
            result_timeout: Duration::from_secs(10),
            max_finished: 2,
            max_active: 2,
            max_waiting: 2,
        })
    }

    #[test]
    fn a_goal_executes_ends_once_and_answers_who_waited_and_who_asks_later() {
        let mut t = table();
        t.accept(id(1), 100).unwrap();
        assert_eq!(t.accept(id(1), 100), Err(AcceptRefusal::Duplicate));
        assert_eq!(t.state(id(1)), Some(GoalState::Executing));
        assert_eq!(t.result_request(id(1), 7), ResultAnswer::Later);
        assert_eq!(t.result_request(id(2), 8), ResultAnswer::Unknown);
        let now = Instant::now();
        assert_eq!(
            t.finish(id(1), GoalEnd::Canceled, 0, now),
            Err(GoalRefusal::State(GoalState::Executing))
        );
        assert_eq!(
            t.finish(id(1), GoalEnd::Succeeded, 5, now),
            Ok((4, vec![7]))
        );
        assert_eq!(
            t.finish(id(1), GoalEnd::Aborted, 5, now),
            Err(GoalRefusal::State(GoalState::Succeeded))
        );
        assert_eq!(t.result_request(id(1), 9), ResultAnswer::Now(4, 5));
        assert_eq!(t.statuses(), vec![(id(1), 100, 4)]);
        assert!(!t.expire(now + Duration::from_secs(9)));
        assert!(t.expire(now + Duration::from_secs(10)));
        assert_eq!(t.result_request(id(1), 9), ResultAnswer::Unknown);
    }

    #[test]
    fn cancel_follows_rcl_policy() {
        let mut t = table();
        assert_eq!(t.cancel(id(1), 0).code, CancelCode::UnknownGoal);
        t.accept(id(1), 100).unwrap();
        t.accept(id(2), 200).unwrap();
        let c = t.cancel(id(1), 0);
        assert_eq!(
            (c.code, c.canceling),
            (CancelCode::None, vec![(id(1), 100)])
        );
        // Canceling already: not cancelable, which rcl reports as terminated.
        assert_eq!(t.cancel(id(1), 0).code, CancelCode::GoalTerminated);
        t.finish(id(1), GoalEnd::Canceled, 0, Instant::now())
            .unwrap();
        assert_eq!(t.cancel(id(1), 0).code, CancelCode::GoalTerminated);
        // By stamp: goals accepted at or before it.
        let c = t.cancel(GoalId::ZERO, 150);
        assert_eq!((c.code, c.canceling), (CancelCode::None, vec![]));
        let c = t.cancel(GoalId::ZERO, 200);
        assert_eq!(c.canceling, vec![(id(2), 200)]);
        t.accept(id(3), 300).unwrap();
        let c = t.cancel(GoalId::ZERO, 0);
        assert_eq!(c.canceling, vec![(id(3), 300)]);
    }

    #[test]
    fn bounds_hold() {
        let mut t = table();
        t.accept(id(1), 1).unwrap();
        t.accept(id(2), 2).unwrap();
        assert_eq!(t.accept(id(3), 3), Err(AcceptRefusal::TooMany));
        assert_eq!(t.result_request(id(1), 1), ResultAnswer::Later);
        assert_eq!(t.result_request(id(1), 2), ResultAnswer::Later);
        assert_eq!(t.result_request(id(1), 3), ResultAnswer::Dropped);
        let now = Instant::now();
        t.finish(id(1), GoalEnd::Aborted, 1, now).unwrap();
        t.finish(id(2), GoalEnd::Aborted, 2, now + Duration::from_millis(1))
            .unwrap();
        for n in 3..6 {
            t.accept(id(n), i64::from(n)).unwrap();
            let end = now + Duration::from_millis(u64::from(n));
            t.finish(id(n), GoalEnd::Succeeded, 0, end).unwrap();
        }
        // Two finished goals kept: the newest.
        assert_eq!(t.statuses(), vec![(id(4), 4, 4), (id(5), 5, 4)]);
        assert!(t.active().is_empty());
    }
}
