//! The answer check (beyond the paper, issue #25): a VLM's answer is checked
//! before the robot drives it.
//!
//! The paper takes the large VLM's list of numbers as the reference path and
//! notes that GPT-4V sometimes picks an unacceptable one. convoi checks each
//! answer with what it already has, and names the markers that fail:
//!
//! - **unpaved** ([`CheckFailure::Unpaved`]): in a context whose catalogue
//!   entry asks for it (`check_paved`), CLIP's paved check (section IV-E, the
//!   one extrapolation uses) on the marker's image patch says it is not paved;
//! - **out of order** ([`CheckFailure::OutOfOrder`]): the marker lies in a
//!   nearer row than the one before it, or was named before — the answer
//!   format asks for the markers in the order the robot visits them, and the
//!   rows run from near to far;
//! - **reversal** ([`CheckFailure::Reversal`]): the leg to the marker turns
//!   back by more than [`CheckParams::reversal_deg`] on the leg before it —
//!   the first leg (from the robot) on the direction of the path being
//!   followed in the same context, when there is one;
//! - **zig-zag** ([`CheckFailure::ZigZag`]): the path turns sharply (more
//!   than [`CheckParams::zigzag_deg`]) at the marker, and the legs into and
//!   out of it go sideways in opposite directions by at least
//!   [`CheckParams::zigzag_lateral`] each: a point thrown out sideways and
//!   back, as a VLM that misreads one number of a row answers it. A sidestep
//!   (sideways, then on ahead) is not one.
//!
//! The check is pure: the caller gives the paved verdicts (one per marker of
//! the table, `None` where the context does not ask or CLIP could not tell)
//! and the previous path's direction; it never reads what a scenario scores
//! (the simulator's stand-in for CLIP reads the rendered ground, see
//! docs/eval.md).

use crate::marking::MarkerTable;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Why a marker of an answer failed the check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckFailure {
    /// CLIP's paved check says its patch is not paved.
    Unpaved,
    /// It lies in a nearer row than the marker before it, or was named before.
    OutOfOrder,
    /// The leg to it turns back on the leg before it (or on the path followed).
    Reversal,
    /// The path turns sharply at it and the opposite way next to it.
    ZigZag,
}

impl CheckFailure {
    /// The failure in words, for the decision stream and logs.
    pub fn describe(self) -> &'static str {
        match self {
            CheckFailure::Unpaved => "its patch is not paved (CLIP's paved check)",
            CheckFailure::OutOfOrder => {
                "out of order (a nearer row than the marker before it, or named twice)"
            }
            CheckFailure::Reversal => "the path turns back there",
            CheckFailure::ZigZag => "the path zig-zags there",
        }
    }
}

/// One marker that failed, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FailedMarker {
    /// The marker's number in the answer.
    pub number: u32,
    /// Why it failed.
    pub failure: CheckFailure,
}

/// The check's thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckParams {
    /// A turn between consecutive legs above this is a reversal, degrees.
    pub reversal_deg: f64,
    /// A turn above this at a marker whose legs in and out go sideways in
    /// opposite directions is a zig-zag, degrees.
    pub zigzag_deg: f64,
    /// How far sideways (across the robot's heading at capture) each of
    /// those legs must go, metres.
    pub zigzag_lateral: f64,
}

impl Default for CheckParams {
    /// 120° for a reversal (a crossing turns 90°); 90° and 1 m for a
    /// zig-zag (a path round a post ahead and back turns by about 60° on
    /// rows 2.5 m apart; a pick thrown two 2 m columns out, by about 115°).
    fn default() -> Self {
        Self {
            reversal_deg: 120.0,
            zigzag_deg: 90.0,
            zigzag_lateral: 1.0,
        }
    }
}

/// An answer as the check sees it.
#[derive(Debug, Clone, Copy)]
pub struct AnswerToCheck<'a> {
    /// The numbers answered, in order (each on the table).
    pub numbers: &'a [u32],
    /// The marker table of the image the answer is about.
    pub table: &'a MarkerTable,
    /// Per marker of the table (index `number − 1`): whether CLIP calls its
    /// patch paved; `None` where not checked or not known (never a failure).
    pub paved: &'a [Option<bool>],
    /// The direction of the path being followed in the same context, in the
    /// robot frame at capture (radians, 0 = straight ahead), if there is one.
    pub previous_heading: Option<f64>,
}

/// The markers of the answer that fail the check (empty: it passes), each
/// once, with the first failure found for it. A number not on the table is
/// not the check's to judge (the parser and [`MarkerTable::path`] refuse it).
pub fn check_answer(answer: &AnswerToCheck<'_>, params: &CheckParams) -> Vec<FailedMarker> {
    let mut failed: Vec<FailedMarker> = Vec::new();
    let fail = |failed: &mut Vec<FailedMarker>, number: u32, failure: CheckFailure| {
        if !failed.iter().any(|f| f.number == number) {
            failed.push(FailedMarker { number, failure });
        }
    };
    let markers: Vec<_> = answer
        .numbers
        .iter()
        .filter_map(|&n| answer.table.get(n))
        .collect();
    for m in &markers {
        let paved = (m.number as usize)
            .checked_sub(1)
            .and_then(|i| answer.paved.get(i).copied().flatten());
        if paved == Some(false) {
            fail(&mut failed, m.number, CheckFailure::Unpaved);
        }
    }
    // The geometry is judged on what is left: an unpaved marker thrown out
    // at the end of a path would otherwise make its innocent neighbour the
    // point of a zig-zag.
    let markers: Vec<_> = markers
        .into_iter()
        .filter(|m| !failed.iter().any(|f| f.number == m.number))
        .collect();
    for (k, m) in markers.iter().enumerate().skip(1) {
        let before = &markers[..k];
        if before.iter().any(|b| b.number == m.number) || m.row < markers[k - 1].row {
            fail(&mut failed, m.number, CheckFailure::OutOfOrder);
        }
    }
    // The legs from the robot (the origin at capture) through the points, and
    // the turn at the start of each: the first against the path followed (or
    // straight ahead, for the zig-zag only).
    let mut headings = Vec::with_capacity(markers.len());
    let mut lateral = Vec::with_capacity(markers.len());
    let mut from = (0.0, 0.0);
    for m in &markers {
        let (dx, dy) = (m.point.0 - from.0, m.point.1 - from.1);
        lateral.push(dy);
        // A leg of zero length has no direction: it takes the one before.
        let h = if dx.hypot(dy) > 1e-9 {
            dy.atan2(dx)
        } else {
            headings.last().copied().unwrap_or(0.0)
        };
        headings.push(h);
        from = m.point;
    }
    let reversal = params.reversal_deg.to_radians();
    let zigzag = params.zigzag_deg.to_radians();
    // turns[k]: the turn into leg k (leg 0 against the path followed, else 0).
    let turns: Vec<f64> = headings
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let before = if k == 0 {
                answer.previous_heading.unwrap_or(0.0)
            } else {
                headings[k - 1]
            };
            wrap(h - before)
        })
        .collect();
    for (k, m) in markers.iter().enumerate() {
        let judged_against_a_path = k > 0 || answer.previous_heading.is_some();
        if judged_against_a_path && turns[k].abs() > reversal {
            fail(&mut failed, m.number, CheckFailure::Reversal);
        }
    }
    // Marker k is between leg k (in) and leg k + 1 (out); the turn there
    // is the turn into leg k + 1.
    for k in 0..markers.len().saturating_sub(1) {
        let (into, out) = (lateral[k], lateral[k + 1]);
        let back = into.signum() != out.signum()
            && into.abs() >= params.zigzag_lateral
            && out.abs() >= params.zigzag_lateral;
        if back && turns[k + 1].abs() > zigzag {
            fail(&mut failed, markers[k].number, CheckFailure::ZigZag);
        }
    }
    failed
}

/// `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::marking::Marker;

    /// A table of markers at `points` (row = index / per_row + 1).
    fn table(points: &[(usize, (f64, f64))]) -> MarkerTable {
        MarkerTable {
            image_size: (640, 360),
            mmvm: true,
            markers: points
                .iter()
                .enumerate()
                .map(|(i, &(row, point))| Marker {
                    number: i as u32 + 1,
                    row,
                    column: 1,
                    cell: None,
                    point,
                    pixel: (0.0, 0.0),
                    label_center: (0.0, 0.0),
                    label_radius: 10.0,
                    label_px: 12.0,
                    beyond_grid: false,
                })
                .collect(),
            dropped: Vec::new(),
        }
    }

    fn check(
        numbers: &[u32],
        t: &MarkerTable,
        paved: &[Option<bool>],
        prev: Option<f64>,
    ) -> Vec<FailedMarker> {
        check_answer(
            &AnswerToCheck {
                numbers,
                table: t,
                paved,
                previous_heading: prev,
            },
            &CheckParams::default(),
        )
    }

    fn lattice() -> MarkerTable {
        // Rows at 2.5 and 5 m, columns at y = 1.5, 0, −1.5.
        table(&[
            (1, (2.5, 1.5)),
            (1, (2.5, 0.0)),
            (1, (2.5, -1.5)),
            (2, (5.0, 1.5)),
            (2, (5.0, 0.0)),
            (2, (5.0, -1.5)),
            (3, (7.5, 4.5)),
            (3, (7.5, 0.0)),
        ])
    }

    #[test]
    fn a_straight_or_gently_bending_path_passes() {
        let t = lattice();
        assert!(check(&[2, 5, 8], &t, &[], None).is_empty());
        assert!(check(&[3, 6], &t, &[], None).is_empty());
        // Keeping to one side, then moving over one column: a bend, not a zig-zag.
        assert!(check(&[2, 6], &t, &[], Some(0.0)).is_empty());
        // Two markers of one row (a sidestep) are in order.
        assert!(check(&[2, 3, 6], &t, &[], None).is_empty());
    }

    #[test]
    fn an_unpaved_marker_fails_and_unknown_pavement_does_not() {
        let t = lattice();
        let mut paved = vec![Some(true); t.len()];
        paved[5] = Some(false);
        paved[4] = None;
        let f = check(&[2, 5, 6], &t, &paved, None);
        assert_eq!(
            f,
            vec![FailedMarker {
                number: 6,
                failure: CheckFailure::Unpaved
            }]
        );
    }

    #[test]
    fn a_nearer_row_after_a_farther_one_or_a_repeat_is_out_of_order() {
        let t = lattice();
        let f = check(&[5, 2], &t, &[], None);
        assert!(f.contains(&FailedMarker {
            number: 2,
            failure: CheckFailure::OutOfOrder
        }));
        let f = check(&[2, 5, 5], &t, &[], None);
        assert_eq!(f[0].number, 5);
        assert_eq!(f[0].failure, CheckFailure::OutOfOrder);
    }

    #[test]
    fn turning_back_is_a_reversal_and_against_the_path_followed_too() {
        // Ahead, then back past the robot.
        let t = table(&[(1, (2.5, 0.0)), (2, (0.5, 0.2))]);
        let f = check(&[1, 2], &t, &[], None);
        assert!(f.contains(&FailedMarker {
            number: 2,
            failure: CheckFailure::Reversal
        }));
        // The first leg alone turns back on a path that led the other way
        // (the robot faces +x, the path followed runs along −x).
        let t = lattice();
        let f = check(&[2], &t, &[], Some(PI));
        assert_eq!(
            f,
            vec![FailedMarker {
                number: 2,
                failure: CheckFailure::Reversal
            }]
        );
        // Without a path followed, the first leg is never a reversal.
        let t = table(&[(1, (-2.0, 0.1))]);
        assert!(check(&[1], &t, &[], None).is_empty());
    }

    #[test]
    fn a_point_thrown_out_sideways_is_a_zig_zag() {
        // Centre, far left, centre: the middle one is the odd one out.
        let t = table(&[(1, (2.5, 0.0)), (2, (3.5, 3.0)), (3, (7.5, 0.0))]);
        let f = check(&[1, 2, 3], &t, &[], None);
        assert!(
            f.contains(&FailedMarker {
                number: 2,
                failure: CheckFailure::ZigZag
            }),
            "{f:?}"
        );
        // A 90° turn onto a crossing with no turn back is not one.
        let t = table(&[(1, (2.5, 0.0)), (2, (2.6, 2.5)), (3, (2.7, 5.0))]);
        assert!(check(&[1, 2, 3], &t, &[], None).is_empty());
        // Nor is going round a post ahead and back (about 60° at the turn).
        let t = table(&[(1, (2.5, 1.5)), (2, (5.0, 0.0))]);
        assert!(check(&[1, 2], &t, &[], None).is_empty());
        // A pick thrown two 2 m columns out of a straight path is.
        let t = table(&[(1, (2.5, 0.0)), (2, (5.0, 4.0)), (3, (7.5, 0.0))]);
        let f = check(&[1, 2, 3], &t, &[], None);
        assert_eq!(f.first().map(|f| f.number), Some(2), "{f:?}");
    }

    #[test]
    fn a_re_ask_table_leaves_out_the_failed_markers_and_renumbers_the_rest() {
        let t = lattice();
        let (r, kept) = t.without(&[2, 5]);
        assert_eq!(r.len(), 6);
        assert_eq!(kept, vec![0, 2, 3, 5, 6, 7]);
        assert!(
            r.markers
                .iter()
                .enumerate()
                .all(|(i, m)| m.number == i as u32 + 1)
        );
        assert_eq!(r.get(2).map(|m| m.point), t.get(3).map(|m| m.point));
        let rejected: Vec<u32> = r
            .dropped
            .iter()
            .filter_map(|d| match d.reason {
                crate::marking::DropReason::Rejected { number } => Some(number),
                _ => None,
            })
            .collect();
        assert_eq!(rejected, vec![2, 5]);
    }

    #[test]
    fn an_unpaved_marker_is_left_out_of_the_geometry() {
        // Left, then thrown far right onto grass: the grass one fails as
        // unpaved, and its neighbour is not blamed for the zig-zag it made.
        let t = table(&[(1, (2.5, 2.5)), (2, (5.0, -3.0))]);
        let paved = [Some(true), Some(false)];
        assert_eq!(
            check(&[1, 2], &t, &paved, None),
            vec![FailedMarker {
                number: 2,
                failure: CheckFailure::Unpaved
            }]
        );
        // Without the paved verdicts the geometry alone flags the bend.
        let f = check(&[1, 2], &t, &[], None);
        assert_eq!(
            f.first().map(|f| f.failure),
            Some(CheckFailure::ZigZag),
            "{f:?}"
        );
    }

    #[test]
    fn numbers_off_the_table_are_not_judged() {
        let t = lattice();
        assert!(check(&[2, 42], &t, &[], None).is_empty());
    }
}
