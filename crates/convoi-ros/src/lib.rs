//! # convoi-ros
//!
//! The DDS side of convoi's robot-I/O seam, without ROS installed: the ROS 2
//! message types written to the IDL ([`msgs`], CDR in [`cdr`]), pure
//! conversions between them and the pipeline's types ([`convert`]), the
//! node on `ros2-client` / RustDDS ([`node`]), and the host's addresses that
//! `ros.interfaces` is checked against ([`interfaces`]). No pipeline logic
//! lives here.
#![forbid(unsafe_code)]

pub mod cdr;
pub mod convert;
pub mod interfaces;
pub mod msgs;
pub mod node;
