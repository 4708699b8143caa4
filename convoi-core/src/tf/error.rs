//! Why a transform could not be looked up.

use crate::time::Stamp;

/// Why [`super::TfBuffer::lookup`] failed; every message names both frames.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    /// A frame no transform has named.
    #[error(
        "no transform from {source_frame:?} to {target:?}: frame {missing:?} does not exist in the transform tree"
    )]
    UnknownFrame {
        /// The frame looked up into.
        target: String,
        /// The frame looked up from.
        source_frame: String,
        /// The one that is unknown.
        missing: String,
    },
    /// Both frames exist, but in trees that do not meet.
    #[error(
        "no transform from {source_frame:?} to {target:?}: the frames are not connected (their roots are {source_root:?} and {target_root:?})"
    )]
    NotConnected {
        /// The frame looked up into.
        target: String,
        /// The frame looked up from.
        source_frame: String,
        /// The root of the target's tree.
        target_root: String,
        /// The root of the source's tree.
        source_root: String,
    },
    /// A transform of the chain is not known at the time asked for.
    #[error(
        "no transform from {source_frame:?} to {target:?} at {requested:?}: {parent:?} → {child:?} is known from {oldest:?} to {newest:?}"
    )]
    Extrapolation {
        /// The frame looked up into.
        target: String,
        /// The frame looked up from.
        source_frame: String,
        /// The edge's parent.
        parent: String,
        /// The edge's child.
        child: String,
        /// The time asked for.
        requested: Stamp,
        /// Its oldest sample.
        oldest: Stamp,
        /// Its newest sample.
        newest: Stamp,
    },
    /// The newest transform between the frames is older than allowed.
    #[error(
        "the transform from {source_frame:?} to {target:?} is {age_s:.2} s old (at most {tolerance_s} s allowed): is the node that publishes it (localisation, the robot's driver) running?"
    )]
    Stale {
        /// The frame looked up into.
        target: String,
        /// The frame looked up from.
        source_frame: String,
        /// How old, seconds.
        age_s: f64,
        /// The tolerance, seconds.
        tolerance_s: f64,
    },
}

/// Why a transform was not put into the tree.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfInsertError {
    /// A frame name is empty.
    #[error("transform {parent:?} → {child:?}: a frame name is empty")]
    EmptyFrame {
        /// The parent given.
        parent: String,
        /// The child given.
        child: String,
    },
    /// A frame given as its own parent.
    #[error("transform {0:?} → {0:?}: a frame cannot be its own parent")]
    SelfParent(String),
    /// The transform would close a loop in the tree.
    #[error(
        "transform {parent:?} → {child:?}: {child:?} is already above {parent:?}, so this would close a loop"
    )]
    Loop {
        /// The parent given.
        parent: String,
        /// The child given.
        child: String,
    },
    /// A translation or rotation component is not finite.
    #[error("transform {parent:?} → {child:?}: not finite")]
    NotFinite {
        /// The parent given.
        parent: String,
        /// The child given.
        child: String,
    },
    /// Older than the history kept behind the newest transform of the frame.
    #[error(
        "transform {parent:?} → {child:?} at {stamp:?} is older than the kept history (newest {newest:?})"
    )]
    TooOld {
        /// The parent given.
        parent: String,
        /// The child given.
        child: String,
        /// Its stamp.
        stamp: Stamp,
        /// The newest sample of the frame.
        newest: Stamp,
    },
    /// The tree already holds the most frames it keeps.
    #[error("frame {frame:?}: the transform tree already holds {max} frames")]
    TooManyFrames {
        /// The new frame.
        frame: String,
        /// The limit.
        max: usize,
    },
}
