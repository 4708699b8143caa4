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
    /// `/tf` as tf2_ros offers and reads it (`DynamicBroadcasterQoS` and
    /// `DynamicListenerQoS` are `rclcpp::QoS(100)`): reliable, volatile, keep
    /// last 100. A reliable reader (RViz's, tf2's listener) gets nothing from
    /// a best-effort writer. (`/tf_static` is [`Qos::Latched`]: tf2_ros's
    /// `StaticBroadcasterQoS` is `QoS(1).transient_local()`.)
    pub const fn tf() -> Self {
        Qos::Reliable {
            depth: 100,
            max_blocking: Duration::from_millis(5),
        }
    }

    /// `/clock` as a simulator offers it: reliable, volatile, keep last 1,
    /// which matches rclcpp's `ClockQoS` subscriptions (the time source of
    /// every `use_sim_time` node: best effort, keep last 1) and reliable
    /// ones alike. A reader of `/clock` takes [`Qos::SensorData`] (best
    /// effort), which matches a best-effort `ClockQoS` publisher
    /// (`ros2 bag play --clock`) too.
    pub const fn clock() -> Self {
        Qos::Reliable {
            depth: 1,
            max_blocking: Duration::from_millis(5),
        }
    }

    /// The history depth: how many samples of the topic are kept.
    pub fn depth(self) -> usize {
        match self {
            Qos::SensorData => 5,
            Qos::Reliable { depth, .. } => depth.max(1),
            Qos::Latched => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tf_and_clock_are_reliable_and_volatile_with_tf2s_and_a_clocks_depth() {
        assert!(matches!(Qos::tf(), Qos::Reliable { depth: 100, .. }));
        assert_eq!(Qos::tf().depth(), 100);
        assert!(matches!(Qos::clock(), Qos::Reliable { depth: 1, .. }));
        assert_eq!(Qos::clock().depth(), 1);
    }
}
