//! # convoi-msgs
//!
//! The ROS 2 message layer, without DDS: the message types written to the
//! IDL with their `.msg` definitions ([`msgs`]), CDR ([`cdr`]), pure
//! conversions between them and the pipeline's types ([`convert`]), and the
//! QoS profiles convoi offers as plain data ([`qos`]). The DDS node
//! (convoi-ros) and the MCAP recordings (convoi-bag) both build on it; MCAP
//! alone never compiles a DDS stack.
#![forbid(unsafe_code)]

pub mod cdr;
pub mod convert;
pub mod msgs;
pub mod qos;
