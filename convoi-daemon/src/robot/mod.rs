//! The robot side of the I/O seam: ROS 2 over DDS. Subscriptions feed the
//! pipeline's slots ([`inputs`]); the control thread's twists and the
//! reference task's decisions go out on their topics ([`outputs`]); the
//! reference task runs on its own thread with the VLM over HTTP
//! ([`reference_loop`]); systemd learns how it goes ([`systemd`]); the
//! status topic and STATUS= line say it in words ([`status`]).

pub mod inputs;
pub mod log_once;
pub mod outputs;
pub mod reference_loop;
pub mod status;
pub mod systemd;
