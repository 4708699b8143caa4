//! The transform tree (ROS's tf2): frames connected by rigid transforms,
//! static (`/tf_static`) or time-stamped (`/tf`), looked up between any two
//! connected frames at a time, with interpolation between stamps.
//!
//! - [`TfBuffer`]: the tree and the recent history of each transform;
//!   [`TfBuffer::lookup`] composes the chain between two frames as tf2's
//!   `lookupTransform(target, source, time)` does.
//! - [`TfError`]: why a lookup failed, naming both frames.
//! - [`planar`]: a 3-D transform as the planar pose the planner uses.
//!
//! The buffer is plain data: the I/O side fills it from messages and asks it
//! for transforms off the control thread.

mod buffer;
mod error;
mod interpolate;

pub use buffer::{DEFAULT_CACHE, MAX_FRAMES, MAX_SAMPLES_PER_FRAME, TfBuffer, TimeQuery};
pub use error::{TfError, TfInsertError};
pub use interpolate::{interpolate, planar};

#[cfg(test)]
mod tests;
