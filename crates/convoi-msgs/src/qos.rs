//! The QoS profiles convoi uses, as plain data: what the DDS node turns into
//! RustDDS policies (convoi-ros) and what a recording says a topic was
//! offered with (convoi-bag).

use std::time::Duration;

/// How a topic's endpoints behave (the ROS 2 QoS profiles convoi uses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Qos {
    /// rclcpp's `SensorDataQoS`: best-effort, volatile, keep last 5. A
    /// best-effort reader matches reliable and best-effort writers alike.
    SensorData,
    /// Reliable, volatile, keep last `depth`; a full send window waits at
    /// most `max_blocking` before the sample is dropped.
    Reliable {
        /// History depth.
        depth: usize,
        /// Longest wait of a publish.
        max_blocking: Duration,
    },
    /// Reliable and transient-local, keep last 1 (latched: late joiners get
    /// the last sample, as RViz's goal tool and `/tf_static` need).
    Latched,
}

impl Qos {
    /// The history depth: how many samples of the topic are kept.
    pub fn depth(self) -> usize {
        match self {
            Qos::SensorData => 5,
            Qos::Reliable { depth, .. } => depth.max(1),
            Qos::Latched => 1,
        }
    }
}
