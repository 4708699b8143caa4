//! The `offered_qos_profiles` channel metadata: the QoS a recorded topic was
//! offered with, as YAML in rosbag2's form, so that `ros2 bag play` offers
//! the same QoS again.

use convoi_msgs::qos::Qos;

/// rosbag2's spelling of an infinite duration in Jazzy (RMW_DURATION_INFINITE:
/// `rosbag2_storage/src/rosbag2_storage/qos.cpp`; see tests/bag/FACTS.md).
const INFINITE: &str = "\n    sec: 9223372036\n    nsec: 854775807";

/// One publisher offering `qos`, as rosbag2 (metadata version 9, Jazzy) writes it.
pub fn offered_qos_yaml(qos: Qos) -> String {
    let (reliability, durability, depth) = match qos {
        Qos::SensorData => ("best_effort", "volatile", 5),
        Qos::Reliable { depth, .. } => ("reliable", "volatile", depth),
        Qos::Latched => ("reliable", "transient_local", 1),
    };
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  \
         deadline:{INFINITE}\n  lifespan:{INFINITE}\n  liveliness: automatic\n  \
         liveliness_lease_duration:{INFINITE}\n  avoid_ros_namespace_conventions: false"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_names_the_policies() {
        let y = offered_qos_yaml(Qos::Latched);
        assert!(y.starts_with("- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: transient_local\n"));
        assert_eq!(y.matches("sec: 9223372036\n    nsec: 854775807").count(), 3);
    }
}
