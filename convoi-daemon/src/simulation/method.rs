//! The methods of `convoi eval`: CoNVOI, its ablations, and plain DWA.

use serde::Serialize;
use std::fmt;

/// How a run decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// CoNVOI: context-based prompts, visual marking, extrapolation (Q2).
    Convoi,
    /// Plain DWA: goal seeking and obstacle avoidance only (Q1).
    Dwa,
    /// CoNVOI without multi-modal visual marking: numbers on obstacles too.
    NoMmvm,
    /// CoNVOI without context-based prompting: one detailed prompt for every context.
    NoCbp,
    /// CoNVOI without extrapolation: a query every time the path runs out.
    NoExtrapolation,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 5] = [
        Method::Convoi,
        Method::Dwa,
        Method::NoMmvm,
        Method::NoCbp,
        Method::NoExtrapolation,
    ];

    /// Whether the method asks a VLM at all.
    pub fn uses_vlm(self) -> bool {
        self != Method::Dwa
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::Convoi => "convoi",
            Method::Dwa => "dwa",
            Method::NoMmvm => "convoi w/o MMVM",
            Method::NoCbp => "convoi w/o CbP",
            Method::NoExtrapolation => "convoi w/o extrapolation",
        })
    }
}
