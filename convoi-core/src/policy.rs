//! When to ask the large VLM (sections IV-D, IV-E): no path yet; the context
//! changed and the path is running out; the path runs out in the same context
//! and extrapolation failed; with an optional lead so the answer arrives in time.
//! Beyond the paper: a path left behind the robot is asked again for.

/// What the reference task should do this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// Send a query (the reason says why).
    Query(QueryReason),
    /// Same context and the path is running out: extrapolate it; query if that fails.
    Extrapolate {
        /// The path runs out only by the predictive lead (its last point is
        /// still beyond d_thresh): a refusal that getting closer can lift
        /// (the point not yet in view or seen by the scan) is no reason to
        /// query yet.
        early: bool,
    },
    /// Keep following the current path.
    Keep,
    /// A query is in flight or a retry is not due yet.
    Wait,
}

/// Why a query is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryReason {
    /// There is no usable reference path.
    NoPath,
    /// CLIP's context differs from the path's and the last point is within d_thresh.
    ContextChanged,
    /// Extrapolation failed (blocked or unpaved) with the last point within d_thresh.
    ExtrapolationFailed,
    /// The robot made no progress along its path for a while: the path is dropped
    /// (the planner falls back to Q1) and a new one is asked for.
    Stuck,
    /// The path has lain behind the robot
    /// ([`ReferencePath::lies_behind`](crate::reference::ReferencePath::lies_behind))
    /// for `reference.behind_after` seconds: the planner has nothing on it
    /// to follow, however far its last point, so it is dropped and a new
    /// one asked for.
    PathBehind,
    /// The answer to the previous query failed the answer check
    /// ([`crate::answer_check`]): the same image asked again once, with the
    /// failing markers left out.
    AnswerRejected,
}

/// What the decision looks at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyInput {
    /// Whether a reference path exists.
    pub has_path: bool,
    /// Whether the current context equals the path's.
    pub same_context: bool,
    /// Whether the path has lain behind the robot for `reference.behind_after`
    /// seconds (the caller keeps the time).
    pub path_behind: bool,
    /// Distance from the robot to the path's last point, metres.
    pub last_point_distance: f64,
    /// d_thresh, metres.
    pub d_thresh: f64,
    /// Predictive querying: the distance the robot covers while an answer
    /// is awaited, v · (expected answer time); 0 is the paper's rule. The
    /// path runs out within the larger of d_thresh and this lead: d_thresh
    /// (≈ v_max · t_query) already allows for the configured latency, the
    /// lead only for a VLM slower than that.
    pub lead: f64,
    /// Whether a query is in flight.
    pub query_in_flight: bool,
    /// Whether a failed query's retry is due (true when nothing failed).
    pub retry_due: bool,
}

/// The paper's querying rule, with d_thresh raised to the predictive lead
/// when the lead is the larger.
pub fn decide(i: &PolicyInput) -> Decision {
    if i.query_in_flight || !i.retry_due {
        return Decision::Wait;
    }
    if !i.has_path {
        return Decision::Query(QueryReason::NoPath);
    }
    // Before the paper's rule, which looks only at the last point's
    // distance: a path behind the robot with its end more than d_thresh
    // away was kept for the rest of the run, the robot on plain DWA.
    if i.path_behind {
        return Decision::Query(QueryReason::PathBehind);
    }
    // Added to d_thresh (not its floor), the lead counted the latency
    // twice: a two-row answer (5 m) ran out as it arrived, and predictive
    // querying asked 1.6 times the queries per metre for hardly an earlier
    // arrival (convoi eval with predictive querying, seed 1).
    let running_out = i.last_point_distance < i.d_thresh.max(i.lead);
    match (running_out, i.same_context) {
        (false, _) => Decision::Keep,
        (true, false) => Decision::Query(QueryReason::ContextChanged),
        (true, true) => Decision::Extrapolate {
            early: i.last_point_distance >= i.d_thresh,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> PolicyInput {
        PolicyInput {
            has_path: true,
            same_context: true,
            path_behind: false,
            last_point_distance: 6.0,
            d_thresh: 4.0,
            lead: 0.0,
            query_in_flight: false,
            retry_due: true,
        }
    }

    #[test]
    fn the_papers_rule() {
        assert_eq!(
            decide(&PolicyInput {
                has_path: false,
                ..input()
            }),
            Decision::Query(QueryReason::NoPath)
        );
        assert_eq!(decide(&input()), Decision::Keep);
        assert_eq!(
            decide(&PolicyInput {
                same_context: false,
                ..input()
            }),
            Decision::Keep
        );
        assert_eq!(
            decide(&PolicyInput {
                last_point_distance: 3.0,
                ..input()
            }),
            Decision::Extrapolate { early: false }
        );
        assert_eq!(
            decide(&PolicyInput {
                last_point_distance: 3.0,
                same_context: false,
                ..input()
            }),
            Decision::Query(QueryReason::ContextChanged)
        );
        assert_eq!(
            decide(&PolicyInput {
                query_in_flight: true,
                has_path: false,
                ..input()
            }),
            Decision::Wait
        );
        assert_eq!(
            decide(&PolicyInput {
                retry_due: false,
                has_path: false,
                ..input()
            }),
            Decision::Wait
        );
        // Predictive: a lead under d_thresh changes nothing (d_thresh
        // already allows for the configured latency)...
        assert_eq!(
            decide(&PolicyInput {
                lead: 2.5,
                ..input()
            }),
            Decision::Keep
        );
        // ...a longer one (a slower VLM) makes the path run out earlier,
        // and says that it is early...
        assert_eq!(
            decide(&PolicyInput {
                lead: 7.0,
                ..input()
            }),
            Decision::Extrapolate { early: true }
        );
        // ...until the last point is within d_thresh itself.
        assert_eq!(
            decide(&PolicyInput {
                lead: 7.0,
                last_point_distance: 3.9,
                ..input()
            }),
            Decision::Extrapolate { early: false }
        );
        // A context change in the lead is a query at once: its answer is
        // what the robot needs next.
        assert_eq!(
            decide(&PolicyInput {
                lead: 7.0,
                same_context: false,
                ..input()
            }),
            Decision::Query(QueryReason::ContextChanged)
        );
    }

    #[test]
    fn a_path_behind_the_robot_is_asked_again_for_however_far_its_end() {
        // Far from its last point (the paper's rule keeps it)...
        assert_eq!(decide(&input()), Decision::Keep);
        // ...a path behind the robot is a query with its own reason,
        assert_eq!(
            decide(&PolicyInput {
                path_behind: true,
                last_point_distance: 13.6,
                ..input()
            }),
            Decision::Query(QueryReason::PathBehind)
        );
        // in a new context too, and before extrapolating it...
        for (same_context, last_point_distance) in [(false, 3.0), (true, 3.0)] {
            assert_eq!(
                decide(&PolicyInput {
                    path_behind: true,
                    same_context,
                    last_point_distance,
                    ..input()
                }),
                Decision::Query(QueryReason::PathBehind)
            );
        }
        // ...but not while a query is in flight or a retry is not due.
        assert_eq!(
            decide(&PolicyInput {
                path_behind: true,
                query_in_flight: true,
                ..input()
            }),
            Decision::Wait
        );
        assert_eq!(
            decide(&PolicyInput {
                path_behind: true,
                retry_due: false,
                ..input()
            }),
            Decision::Wait
        );
    }
}
