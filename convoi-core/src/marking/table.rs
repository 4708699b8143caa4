//! The marker table: number → where it lies, and every dropped candidate with why.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One number drawn on the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// The number the VLM sees, from 1.
    pub number: u32,
    /// Candidate row i (1 = nearest).
    pub row: usize,
    /// Candidate column j (1 = leftmost on the robot, +y).
    pub column: usize,
    /// The grid cell (ix, iy) of the candidate, `None` beyond the grid.
    pub cell: Option<(usize, usize)>,
    /// Robot-frame ground point, metres.
    pub point: (f64, f64),
    /// Where the point is in the image, pixels.
    pub pixel: (f64, f64),
    /// Where the label is drawn (the pixel, moved inward when it would be cut by the border).
    pub label_center: (f64, f64),
    /// Label disc radius, pixels.
    pub label_radius: f64,
    /// Label text size, pixels.
    pub label_px: f64,
    /// Whether the point lies beyond the grid (line of sight checked up to its edge).
    pub beyond_grid: bool,
}

/// Why a candidate got no number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum DropReason {
    /// The segment from the robot crosses an inflated obstacle cell (eq. 2).
    Blocked {
        /// The first blocked cell (ix, iy).
        cell: (usize, usize),
    },
    /// No obstacle cell is in the way, but the scan saw nothing of part of the
    /// segment (behind a return beyond the grid, an invalid beam, outside the
    /// field of view): unknown space is not free.
    Unseen,
    /// The point is not in front of the camera.
    BehindCamera,
    /// The point projects off the image.
    OutsideImage {
        /// Where it projects, pixels.
        pixel: (f64, f64),
    },
    /// Left out of the re-asked image after an answer failed the answer
    /// check ([`crate::answer_check`]): the answer named it and it failed,
    /// or CLIP called its patch unpaved.
    Rejected {
        /// Its number on the image first asked about.
        number: u32,
    },
    /// Its label would overlap an earlier label even at the smallest size.
    Overlap {
        /// Row of the candidate whose label is in the way.
        with_row: usize,
        /// Column of that candidate.
        with_column: usize,
    },
}

/// A candidate without a number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    /// Candidate row i.
    pub row: usize,
    /// Candidate column j.
    pub column: usize,
    /// Robot-frame ground point, metres.
    pub point: (f64, f64),
    /// Why.
    #[serde(flatten)]
    pub reason: DropReason,
}

/// A number that is not on the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("marker {number} is not on the image (it has markers 1 to {count})")]
pub struct UnknownMarker {
    /// The number asked for.
    pub number: u32,
    /// How many markers the image has.
    pub count: usize,
}

/// I^Mark_t's numbers and where they lie.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerTable {
    /// Image width and height, pixels.
    pub image_size: (u32, u32),
    /// Whether candidates were checked for line of sight (false: the "no MMVM" ablation).
    pub mmvm: bool,
    /// The markers, numbers 1, 2, … in order.
    pub markers: Vec<Marker>,
    /// The candidates that got no number.
    pub dropped: Vec<Dropped>,
}

impl MarkerTable {
    /// Number of markers on the image.
    pub fn len(&self) -> usize {
        self.markers.len()
    }

    /// Whether the image has no marker.
    pub fn is_empty(&self) -> bool {
        self.markers.is_empty()
    }

    /// The marker with this number.
    pub fn get(&self, number: u32) -> Option<&Marker> {
        let i = (number as usize).checked_sub(1)?;
        self.markers.get(i).filter(|m| m.number == number)
    }

    /// The table without the markers `numbers` (each dropped as
    /// [`DropReason::Rejected`]), the others renumbered 1, 2, … in order, and
    /// for each marker left its index in `self`: the table of a re-ask.
    pub fn without(&self, numbers: &[u32]) -> (MarkerTable, Vec<usize>) {
        let mut table = MarkerTable {
            image_size: self.image_size,
            mmvm: self.mmvm,
            markers: Vec::with_capacity(self.markers.len()),
            dropped: self.dropped.clone(),
        };
        let mut kept = Vec::with_capacity(self.markers.len());
        for (i, m) in self.markers.iter().enumerate() {
            if numbers.contains(&m.number) {
                table.dropped.push(Dropped {
                    row: m.row,
                    column: m.column,
                    point: m.point,
                    reason: DropReason::Rejected { number: m.number },
                });
            } else {
                table.markers.push(Marker {
                    number: table.markers.len() as u32 + 1,
                    ..*m
                });
                kept.push(i);
            }
        }
        (table, kept)
    }

    /// The robot-frame points of `numbers`, in order: 𝒯^rob_ref = X^O_t(ℳ_ref).
    pub fn path(&self, numbers: &[u32]) -> Result<Vec<(f64, f64)>, UnknownMarker> {
        numbers
            .iter()
            .map(|&number| {
                self.get(number).map(|m| m.point).ok_or(UnknownMarker {
                    number,
                    count: self.markers.len(),
                })
            })
            .collect()
    }
}
