//! The "no CbP" ablation for the ground-truth annotator (a stand-in for a VLM).
//!
//! Without a context-based behaviour prompt, a VLM gets one detailed prompt
//! for every context and, the paper found, loses the intricate behaviours
//! (between-people, crosswalks) first. The stand-in for that: the annotator's
//! own verdicts on each marker (acceptable ground, clearance) but not the
//! scenario's behaviour regions (the context's rules), and in each row the
//! marker closest to the straight line to the goal.

use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use convoi_sim::{Annotator, Rejection, World};

/// The generic-prompt pick: acceptable markers nearest the line to the goal, near to far.
pub fn answer_without_context(
    annotator: &Annotator,
    world: &World,
    table: &MarkerTable,
    capture: Pose2,
) -> Vec<u32> {
    let goal = world.scenario().goal();
    let (ox, oy) = (capture.x, capture.y);
    let (gx, gy) = (goal.0 - ox, goal.1 - oy);
    let len = gx.hypot(gy).max(1e-9);
    let off_line = |p: (f64, f64)| ((p.0 - ox) * gy - (p.1 - oy) * gx).abs() / len;
    let verdicts: Vec<_> = annotator
        .verdicts(world.rules(), table, capture)
        .into_iter()
        // The behaviour regions are the context's rules, which a generic
        // prompt does not carry: only ground and clearance count here.
        .filter(|v| v.rejection.is_none_or(|r| r == Rejection::Forbidden))
        .collect();
    let mut rows: Vec<usize> = verdicts.iter().map(|v| v.row).collect();
    rows.sort_unstable();
    rows.dedup();
    rows.into_iter()
        .filter_map(|row| {
            verdicts
                .iter()
                .filter(|v| v.row == row)
                .min_by(|a, b| {
                    off_line(a.world)
                        .total_cmp(&off_line(b.world))
                        .then(a.number.cmp(&b.number))
                })
                .map(|v| v.number)
        })
        .collect()
}
