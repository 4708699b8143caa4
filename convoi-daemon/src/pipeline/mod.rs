//! The CoNVOI pipeline above the robot-I/O seam: the same code whether the
//! inputs come from DDS, the simulator or an MCAP replay.
//!
//! - [`slots`]: the newest inputs, lock-free (arc-swap), written by the I/O side
//!   through [`ingest`] (a ROS message into its slot, the same on every side).
//! - [`control`]: the control step — O_t, Q1/Q2 planning, staleness, goal — which
//!   never waits on anything and allocates nothing after warm-up.
//! - [`realtime`]: the control step on a real-time thread with absolute deadlines
//!   (the robot side), its output through a latest-value [`mailbox`], its timing
//!   in lock-free [`histogram`]s; [`rt_sys`]: the kernel calls behind it.
//! - [`reference_task`]: when to query the VLM, marking, answers → paths, extrapolation.
//! - [`driver`]: the one loop around the reference task — its tick, the query
//!   in flight, answer delivery, and what it decided into the side's sink.
//! - [`goals`]: the goal in force, whoever sent it — its frame brought into
//!   odom through the transform tree every period, progress, its outcome.
//! - [`answerer`]: the port for whoever answers a query; [`http_vlm`]: the
//!   configured VLM providers over HTTP behind it.
//! - [`perception`]: the context / paved-check trait; [`clip_perception`]: CLIP
//!   behind it (or nothing).
//! - [`decisions`]: the decision stream, its topic and schema.
//! - [`live_view`]: the recorder's tap into the Foxglove live view (the
//!   robot's and `convoi demo --live`'s).
//! - [`mounts`]: where the sensors sit, as the `/tf_static` a robot publishes.

mod answer_check;
pub mod answerer;
pub mod clip_perception;
pub mod control;
pub mod decisions;
pub mod driver;
pub mod goals;
pub mod histogram;
pub mod http_vlm;
pub mod ingest;
pub mod live_view;
pub mod mailbox;
pub mod mounts;
pub mod perception;
pub mod realtime;
pub mod reference_task;
// The libc calls for SCHED_FIFO, affinity, mlockall and absolute sleeps.
#[allow(unsafe_code)]
pub mod rt_sys;
pub mod scan_wake;
pub mod slots;
#[cfg(test)]
mod test_support;
