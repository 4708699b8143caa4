//! The action server: ros2-client's `ActionServer` endpoints (which name and
//! type the five DDS topics as rmw does) driven by convoi's own goal
//! bookkeeping ([`GoalTable`]), with a synchronous handle for the daemon.
//!
//! Not ros2-client's `AsyncActionServer`, whose protocol is wrong in ways a
//! Nav2 client notices:
//! - `send_result_response` waits until a result request for the goal
//!   arrives, blocking whoever ends the goal, and answers only that one
//!   request; results are not kept for later requests, and a request for an
//!   unknown goal is never answered. Here every request is answered at once
//!   or when the goal ends, results are kept ([`GoalLimits`]), an unknown
//!   goal gets `STATUS_UNKNOWN`, as rclcpp_action does.
//! - `abort_executing_goal` sends no result, and `send_result_response`
//!   then refuses the aborted goal: its client never gets one.
//! - finished goals leave the status array whenever the next new goal is
//!   taken (`get_new_goal`), not when their result expires.
//! - its cancel answers are `ERROR_REJECTED` for an unknown or ended goal
//!   (not `ERROR_UNKNOWN_GOAL_ID` / `ERROR_GOAL_TERMINATED`) and its stamp
//!   filter is "before", not rcl's "at or before".
//! - `receive_new_goal` drops a duplicate goal id without an answer.
//!
//! ros2-client's synchronous `ActionServer` has no async receive, and its
//! accessors borrow it mutably one endpoint at a time, so the request loop
//! polls it ([`ActionServerOptions::poll_period`]). Its cancel request type
//! keeps the goal info private: it is read through its CDR bytes.

use super::goals::{GoalEnd, GoalId, GoalLimits, GoalRefusal, GoalState, GoalTable};
use super::wire::{self, Wire};
use crate::msgs::RosAction;
use ros2_client::action::ActionServerQosPolicies;
use ros2_client::dds::ServiceMapping;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{QosProfile, RmwRequestId};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use thiserror::Error;

type Endpoints<A> = ros2_client::dds::ActionServer<
    Wire<<A as RosAction>::Goal>,
    Wire<<A as RosAction>::Result>,
    Wire<<A as RosAction>::Feedback>,
>;

/// What the daemon learns from clients, polled with [`ActionServer::poll_event`].
#[derive(Debug, Clone, PartialEq)]
pub enum ActionEvent<G> {
    /// A goal was accepted (the decider said yes) and is executing: the
    /// daemon works on it and ends it with `succeed`, `abort` or `canceled`.
    /// A goal already executing is the daemon's to preempt: Nav2's
    /// `SimpleActionServer` aborts it with an empty result (`abort(old,
    /// Default::default())`).
    NewGoal {
        /// The goal's id.
        id: GoalId,
        /// The goal.
        goal: G,
    },
    /// A client asked to cancel goal `id`, which is now canceling (the
    /// request was answered "accepted"): the daemon stops and ends it with
    /// [`ActionServer::canceled`] (or `succeed` / `abort`, which rcl allows).
    CancelRequested {
        /// The goal's id.
        id: GoalId,
    },
}

/// Why a command of the daemon was not carried out.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ActionError {
    /// No such goal (never accepted, or its result expired).
    #[error("action {action}: no goal {id}")]
    UnknownGoal {
        /// The action.
        action: String,
        /// The goal.
        id: GoalId,
    },
    /// The goal's state does not allow it (ended already, or `canceled`
    /// without a cancel request).
    #[error("action {action}: goal {id} is {state:?}")]
    WrongState {
        /// The action.
        action: String,
        /// The goal.
        id: GoalId,
        /// Its state.
        state: GoalState,
    },
    /// DDS did not take the message (the goal's state changed regardless).
    #[error("action {action}: DDS: {message}")]
    Dds {
        /// The action.
        action: String,
        /// RustDDS's message.
        message: String,
    },
    /// [`ActionServer::spawn`] was called twice.
    #[error("action {0}: request loop already running")]
    AlreadySpawned(String),
}

/// How the server is set up; [`Default`] is rcl_action's QoS with
/// rclcpp's bookkeeping, bounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActionServerOptions {
    /// How requests and replies map to DDS: `Enhanced` for rmw_fastrtps (the
    /// Jazzy default), `Cyclone` for rmw_cyclonedds.
    pub service_mapping: ServiceMapping,
    /// How long a finished goal's result is kept (from its end). 900 s is
    /// what Nav2 Jazzy's bt_navigator gives `navigate_to_pose`
    /// (`action_server_result_timeout`) and Humble's rcl default; Jazzy's
    /// rcl_action default, which the controller server's `follow_path`
    /// keeps, is 10 s. Longer is safe: [`max_finished_goals`](Self::max_finished_goals)
    /// bounds the count.
    pub result_timeout: Duration,
    /// Finished goals (results, status entries) kept at most.
    pub max_finished_goals: usize,
    /// Active goals at most; more new goals are rejected.
    pub max_active_goals: usize,
    /// Result requests waiting on one goal at most; more are dropped.
    pub max_result_requests_per_goal: usize,
    /// Events kept for the daemon at most (see [`ActionServer::poll_event`]).
    pub event_capacity: usize,
    /// How often the request loop looks for requests when idle.
    pub poll_period: Duration,
}

impl Default for ActionServerOptions {
    fn default() -> Self {
        Self {
            service_mapping: ServiceMapping::Enhanced,
            result_timeout: Duration::from_secs(900),
            max_finished_goals: 64,
            max_active_goals: 8,
            max_result_requests_per_goal: 16,
            event_capacity: 32,
            poll_period: Duration::from_millis(10),
        }
    }
}

/// rcl_action's default QoS: the three services `rmw_qos_profile_services_default`
/// and feedback `rmw_qos_profile_default` (reliable, volatile, keep last 10),
/// status `rcl_action_qos_profile_status_default` (reliable, transient local,
/// keep last 1).
pub fn default_qos() -> ActionServerQosPolicies {
    let reliable = |depth| {
        QosProfile::subscription_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth })
    };
    ActionServerQosPolicies {
        goal_service: reliable(10),
        result_service: reliable(10),
        cancel_service: reliable(10),
        feedback_publisher: reliable(10),
        status_publisher: reliable(1).durability(Durability::TransientLocal),
    }
}

/// Decides whether a new goal is accepted: `Err(reason)` rejects it. Runs in
/// the request loop (before the goal request is answered, as rclcpp's
/// `handle_goal`), so it must be quick and must not call the server.
pub type GoalDecider<G> = Box<dyn Fn(&G) -> Result<(), String> + Send + Sync>;

/// Counts of what was dropped or failed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ActionCounters {
    /// Events the daemon did not poll in time (their goal ended: a new goal
    /// aborted, a cancel finished as canceled, both with the default result).
    pub dropped_events: u64,
    /// Result requests dropped (too many waiting on one goal).
    pub dropped_result_requests: u64,
    /// Requests that could not be read, messages DDS did not take.
    pub dds_errors: u64,
}

/// The state behind the lock: the endpoints, the goals, the daemon's events.
pub(super) struct Inner<A: RosAction> {
    pub(super) dds: Endpoints<A>,
    pub(super) goals: GoalTable<A::Result, RmwRequestId>,
    pub(super) events: VecDeque<ActionEvent<A::Goal>>,
    pub(super) counters: ActionCounters,
}

/// What the handle and the request loop share.
pub(super) struct Shared<A: RosAction> {
    pub(super) name: String,
    pub(super) options: ActionServerOptions,
    pub(super) decide: GoalDecider<A::Goal>,
    inner: Mutex<Inner<A>>,
}

/// A ROS 2 action server for action `A`, driven from synchronous code: the
/// daemon polls [`poll_event`](Self::poll_event) and answers with
/// [`feedback`](Self::feedback), [`succeed`](Self::succeed),
/// [`abort`](Self::abort) and [`canceled`](Self::canceled); the request loop
/// ([`spawn`](Self::spawn), or [`process_requests`](Self::process_requests)
/// by hand) answers the goal, cancel and result services. Every call returns
/// at once; the status array is published on every change. The loop ends
/// when the server is dropped.
pub struct ActionServer<A: RosAction> {
    shared: Arc<Shared<A>>,
    spawned: AtomicBool,
}

impl<A: RosAction> std::fmt::Debug for ActionServer<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ActionServer")
            .field("name", &self.shared.name)
            .finish_non_exhaustive()
    }
}

impl<A: RosAction> ActionServer<A> {
    pub(crate) fn new(
        name: String,
        dds: Endpoints<A>,
        options: ActionServerOptions,
        decide: GoalDecider<A::Goal>,
    ) -> Self {
        let goals = GoalTable::new(GoalLimits {
            result_timeout: options.result_timeout,
            max_finished: options.max_finished_goals,
            max_active: options.max_active_goals,
            max_waiting: options.max_result_requests_per_goal,
        });
        let inner = Inner {
            dds,
            goals,
            events: VecDeque::new(),
            counters: ActionCounters::default(),
        };
        let server = Self {
            shared: Arc::new(Shared {
                name,
                options,
                decide,
                inner: Mutex::new(inner),
            }),
            spawned: AtomicBool::new(false),
        };
        // An empty status array for late joiners (transient local).
        server.shared.lock().publish_status(&server.shared.name);
        server
    }

    /// The action's absolute name (`/navigate_to_pose`).
    pub fn name(&self) -> &str {
        &self.shared.name
    }

    /// Runs the request loop on `rt` (which needs its time driver) until the
    /// server is dropped.
    pub fn spawn(&self, rt: &tokio::runtime::Handle) -> Result<(), ActionError> {
        if self.spawned.swap(true, Ordering::SeqCst) {
            return Err(ActionError::AlreadySpawned(self.shared.name.clone()));
        }
        let weak = Arc::downgrade(&self.shared);
        let period = self.shared.options.poll_period;
        rt.spawn(async move {
            loop {
                let handled = match weak.upgrade() {
                    Some(shared) => shared.process_requests(),
                    None => break,
                };
                if handled == 0 {
                    tokio::time::sleep(period).await;
                } else {
                    tokio::task::yield_now().await;
                }
            }
        });
        Ok(())
    }

    /// Answers the requests that have arrived (at most a batch of each
    /// service) and forgets expired results; how many requests it handled.
    /// The loop of [`spawn`](Self::spawn) calls it.
    pub fn process_requests(&self) -> usize {
        self.shared.process_requests()
    }

    /// The oldest event not polled yet, if any. Never blocks.
    pub fn poll_event(&self) -> Option<ActionEvent<A::Goal>> {
        self.shared.lock().events.pop_front()
    }

    /// Publishes feedback on active goal `id`.
    pub fn feedback(&self, id: GoalId, feedback: A::Feedback) -> Result<(), ActionError> {
        let mut inner = self.shared.lock();
        inner
            .goals
            .check_active(id)
            .map_err(|r| self.shared.refusal(id, r))?;
        inner
            .dds
            .send_feedback(wire::uuid(id), Wire(feedback))
            .map_err(|e| {
                inner.counters.dds_errors += 1;
                ActionError::Dds {
                    action: self.shared.name.clone(),
                    message: format!("feedback: {e}"),
                }
            })
    }

    /// Ends goal `id` as `SUCCEEDED` with `result`.
    pub fn succeed(&self, id: GoalId, result: A::Result) -> Result<(), ActionError> {
        self.shared.finish(id, GoalEnd::Succeeded, result)
    }

    /// Ends goal `id` as `ABORTED` with `result` (also a goal preempted by a
    /// newer one, as Nav2 does).
    pub fn abort(&self, id: GoalId, result: A::Result) -> Result<(), ActionError> {
        self.shared.finish(id, GoalEnd::Aborted, result)
    }

    /// Ends goal `id`, which a client asked to cancel, as `CANCELED`.
    pub fn canceled(&self, id: GoalId, result: A::Result) -> Result<(), ActionError> {
        self.shared.finish(id, GoalEnd::Canceled, result)
    }

    /// The goal's state, if it is known.
    pub fn state(&self, id: GoalId) -> Option<GoalState> {
        self.shared.lock().goals.state(id)
    }

    /// The goals executing or canceling, oldest first.
    pub fn active_goals(&self) -> Vec<GoalId> {
        self.shared.lock().goals.active()
    }

    /// What was dropped or failed so far.
    pub fn counters(&self) -> ActionCounters {
        self.shared.lock().counters
    }
}

impl<A: RosAction> Shared<A> {
    pub(super) fn lock(&self) -> MutexGuard<'_, Inner<A>> {
        // A panic elsewhere while holding the lock leaves consistent data
        // (every change is a single step): go on with it.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn refusal(&self, id: GoalId, refusal: GoalRefusal) -> ActionError {
        match refusal {
            GoalRefusal::Unknown => ActionError::UnknownGoal {
                action: self.name.clone(),
                id,
            },
            GoalRefusal::State(state) => ActionError::WrongState {
                action: self.name.clone(),
                id,
                state,
            },
        }
    }

    fn finish(&self, id: GoalId, end: GoalEnd, result: A::Result) -> Result<(), ActionError> {
        let mut inner = self.lock();
        let sent = inner.finish(&self.name, id, end, result);
        match sent {
            Err(r) => Err(self.refusal(id, r)),
            Ok(true) => Ok(()),
            Ok(false) => Err(ActionError::Dds {
                action: self.name.clone(),
                message: "result or status not sent".into(),
            }),
        }
    }
}
