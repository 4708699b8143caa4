//! Recording planning inputs from simulated runs (`convoi eval
//! --record-plan-inputs FILE`): every Nth control step that ran the planner,
//! across all runs in order, for the planner's equality test
//! (`convoi-core/tests/dwa_equality.rs`, docs/planner.md).

use crate::pipeline::control::ControlLoop;
use convoi_core::planner::plan_record::PlanRecords;
use std::sync::{Arc, Mutex};

/// The planning steps kept so far; clones share them.
#[derive(Debug, Clone)]
pub struct PlanInputLog {
    inner: Arc<Mutex<State>>,
}

#[derive(Debug)]
struct State {
    every: usize,
    seen: usize,
    records: PlanRecords,
}

impl PlanInputLog {
    /// Keeps every `every`th planning step (at least every one).
    pub fn new(every: usize) -> Self {
        Self {
            inner: Arc::new(Mutex::new(State {
                every: every.max(1),
                seen: 0,
                records: PlanRecords::default(),
            })),
        }
    }

    /// Looks at the control step `control` just took: counts it if it
    /// planned, and keeps it if its turn has come.
    pub fn observe(&self, control: &ControlLoop) {
        let Some((input, report)) = control.last_plan() else {
            return;
        };
        let mut s = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        s.seen += 1;
        if s.seen.is_multiple_of(s.every) {
            let planner = control.planner();
            s.records
                .push(planner.params(), planner.speed_cap(), &input, &report);
        }
    }

    /// The records kept.
    pub fn records(&self) -> PlanRecords {
        self.inner
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .records
            .clone()
    }
}
