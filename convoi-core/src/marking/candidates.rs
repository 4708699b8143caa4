//! The l × m candidate grid g_ij of section IV-B.

use serde::{Deserialize, Serialize};

/// How candidates are laid out and checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarkingParams {
    /// l: rows of candidates ahead of the robot.
    pub rows: usize,
    /// m: candidates per row.
    pub columns: usize,
    /// d_row: metres between rows, and from the robot to the first row.
    pub row_spacing: f64,
    /// d_col: metres between columns; the columns are centred on the robot's heading.
    pub column_spacing: f64,
    /// Multi-modal visual marking: keep only candidates in line of sight on O_t
    /// (eq. 2). `false` is the paper's "no MMVM" ablation: every candidate that
    /// lands on the image is numbered, obstacles included.
    pub mmvm: bool,
}

impl Default for MarkingParams {
    /// The paper's indoor values: l = 3, m = 6, d_row = 2.5 m, d_col = 2 m, with MMVM.
    fn default() -> Self {
        Self {
            rows: 3,
            columns: 6,
            row_spacing: 2.5,
            column_spacing: 2.0,
            mmvm: true,
        }
    }
}

/// One candidate grid point before any check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Row i, 1 = nearest.
    pub row: usize,
    /// Column j, 1 = leftmost (largest y).
    pub column: usize,
    /// Robot-frame ground point, metres.
    pub point: (f64, f64),
}

/// The candidates, nearest row first, left to right (+y to −y) in each row:
/// `x_i = i · d_row`, `y_j = ((m + 1) / 2 − j) · d_col`.
pub fn candidates(params: &MarkingParams) -> impl Iterator<Item = Candidate> + '_ {
    let mid = (params.columns as f64 + 1.0) / 2.0;
    (1..=params.rows).flat_map(move |row| {
        (1..=params.columns).map(move |column| Candidate {
            row,
            column,
            point: (
                row as f64 * params.row_spacing,
                (mid - column as f64) * params.column_spacing,
            ),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_layout() {
        let c: Vec<_> = candidates(&MarkingParams::default()).collect();
        assert_eq!(c.len(), 18);
        assert_eq!(c[0].point, (2.5, 5.0));
        assert_eq!(c[5].point, (2.5, -5.0));
        assert_eq!(c[6].point, (5.0, 5.0));
        assert_eq!(c[17].point, (7.5, -5.0));
        assert_eq!((c[8].row, c[8].column), (2, 3));
        assert_eq!(c[8].point, (5.0, 1.0));
    }
}
