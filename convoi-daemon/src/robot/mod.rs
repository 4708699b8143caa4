//! The robot side of the I/O seam: ROS 2 over DDS. The daemon's lifecycle,
//! configured → active → deactivated, is [`daemon`]. Subscriptions feed the
//! pipeline's slots ([`inputs`]); the control thread's twists and the
//! reference task's decisions go out on their topics ([`outputs`]); the
//! reference task runs on its own thread with the VLM over HTTP
//! ([`reference_loop`]); systemd learns how it goes ([`systemd`]); the
//! status topic and STATUS= line say it in words ([`status`]), `/diagnostics`
//! says it per part with a level ([`diagnostics`]), `/rosout` carries the
//! log ([`rosout`]) and the log says when an input goes stale or the mode
//! changes ([`log_transitions`]); DDS discovery
//! tells of other writers on convoi's topics ([`conflicts`]); goals from the
//! live view's viewers go where the goal topic's go (`live_goals`). What the host
//! must provide is checked at configure time ([`preflight`]); what decides
//! between CoNVOI and plain DWA is [`mode`]; a stop signal
//! ([`signals`]) or a panic in any thread ([`panic_stop`]) ends in zero
//! twists and closed files.

pub mod actions;
mod active;
pub mod clock;
mod configured;
pub mod conflicts;
pub mod daemon;
mod daemon_errors;
mod deactivated;
pub mod diagnostics;
// statvfs(3) for the recorder's free disk space.
#[allow(unsafe_code)]
mod disk_space;
pub mod goals;
pub mod inputs;
mod live_goals;
pub mod log_once;
pub mod log_transitions;
pub mod mode;
pub mod outputs;
pub mod panic_stop;
pub mod preflight;
mod realtime_grant;
mod recording;
pub mod reference_loop;
pub mod rosout;
mod sensor_frames;
pub mod signals;
pub mod status;
pub mod systemd;
pub mod tf_listener;
mod tf_static;

pub use clock::ros_now;
