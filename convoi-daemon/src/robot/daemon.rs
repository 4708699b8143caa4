//! The daemon's lifecycle (`convoi run`), in three states, one file each:
//!
//! - [`Configured`] (`configured.rs`): the platform file, its catalogue,
//!   `ROS_DOMAIN_ID`, the interfaces, the VLM client and its keys, the camera
//!   model, the recording directory and the live view's port, all resolved
//!   and checked; DDS is not open yet, so every failure here is a
//!   [`ConfigureError`] (exit 78).
//! - [`Active`] (`active.rs`, made by [`Configured::activate`]): the async
//!   runtime, the DDS node, the recorder, the subscriptions feeding the
//!   slots, the publishers, the control thread and the cmd_vel thread, the
//!   watchdog and the reference loop; the robot can move.
//! - [`Deactivated`] (`deactivated.rs`, made by [`Active::run_until_stopped`]):
//!   the status loop ran until a stop signal, a panic or `--exit-after`; the
//!   zero twists are published, the tasks stopped, the recording finished
//!   and the timing figures written.
//!
//! Data flows one way through them: what `Configured` resolved is consumed by
//! `activate`, which hands the running threads and their counters to
//! `Active`; the status loop reads those counters, and deactivation stops
//! the threads in order (reference loop, control thread, cmd_vel thread,
//! watchdog, recorder).
//!
//! The states are types rather than one enum: each step consumes the state
//! before it, so a daemon cannot be activated twice or run without having
//! been activated, and each state holds only what exists in it (no fields
//! that are `None` until some step has run). Each step logs one line.

pub use super::active::Active;
pub use super::configured::{Configured, Setup};
pub use super::daemon_errors::{ActivateError, ConfigureError, StatsError};
pub use super::deactivated::Deactivated;
use std::fmt;

/// How the daemon drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// CoNVOI: DWA Q2 on the VLM's reference paths (a VLM, a camera and
    /// CLIP are all usable).
    Convoi,
    /// Plain DWA (Q1) toward the goal: one of the three is missing.
    Dwa,
}

impl Mode {
    /// CoNVOI when a VLM, a camera and CLIP are all there, plain DWA otherwise.
    pub fn choose(vlm: bool, camera: bool, clip: bool) -> Mode {
        if vlm && camera && clip {
            Mode::Convoi
        } else {
            Mode::Dwa
        }
    }

    /// The name in the log, the status and the decision stream.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Convoi => "convoi",
            Mode::Dwa => "dwa",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convoi_needs_the_vlm_the_camera_and_clip() {
        assert_eq!(Mode::choose(true, true, true), Mode::Convoi);
        for (vlm, camera, clip) in [
            (false, true, true),
            (true, false, true),
            (true, true, false),
            (false, false, false),
        ] {
            assert_eq!(Mode::choose(vlm, camera, clip), Mode::Dwa);
        }
    }

    #[test]
    fn the_names_are_those_of_the_log_and_status() {
        assert_eq!(Mode::Convoi.to_string(), "convoi");
        assert_eq!(Mode::Dwa.to_string(), "dwa");
    }
}
