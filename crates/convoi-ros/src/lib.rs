//! # convoi-ros
//!
//! The DDS side of convoi's robot-I/O seam, without ROS installed: the node
//! on `ros2-client` / RustDDS ([`node`]), its action servers ([`action`]) and the host's addresses that
//! `ros.interfaces` is checked against ([`interfaces`]). The message types
//! ([`msgs`]), CDR ([`cdr`]) and the pure conversions ([`convert`]) live in
//! convoi-msgs, which knows no DDS, and are re-exported here. No pipeline
//! logic lives here.
#![forbid(unsafe_code)]

pub mod action;
pub mod interfaces;
pub mod node;

pub use convoi_msgs::{cdr, convert, msgs};
