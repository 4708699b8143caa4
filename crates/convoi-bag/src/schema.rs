//! `ros2msg` schemas as rosbag2 writes them into MCAP: the type's own `.msg`
//! text, then each type it uses (transitively, in order of first use) after
//! a line of 80 `=` and a `MSG: package/Type` line.

use convoi_msgs::msgs::definition;

const SEPARATOR: &str =
    "================================================================================";

/// The primitive field types of the ROS IDL.
fn is_primitive(t: &str) -> bool {
    matches!(
        t,
        "bool"
            | "byte"
            | "char"
            | "float32"
            | "float64"
            | "int8"
            | "uint8"
            | "int16"
            | "uint16"
            | "int32"
            | "uint32"
            | "int64"
            | "uint64"
            | "string"
            | "wstring"
    ) || t.starts_with("string<=")
}

/// The nested types a definition of package `pkg` uses, as `package/Type`.
fn dependencies(pkg: &str, def: &str) -> Vec<String> {
    def.lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(|t| t.split('[').next().unwrap_or(t))
        .filter(|t| !is_primitive(t))
        .map(|t| {
            if t.contains('/') {
                t.replace("/msg/", "/")
            } else {
                format!("{pkg}/{t}")
            }
        })
        .collect()
}

/// The `ros2msg` schema text of `type_name` (`package/msg/Type`), or `None`
/// for a type (or a nested type) convoi does not know.
pub fn ros2msg(type_name: &str) -> Option<String> {
    let (pkg, _) = type_name.split_once('/')?;
    let own = definition(type_name)?;
    let mut text = own.to_string();
    let mut seen: Vec<String> = Vec::new();
    let mut todo: Vec<String> = dependencies(pkg, own);
    todo.reverse();
    while let Some(dep) = todo.pop() {
        if seen.contains(&dep) {
            continue;
        }
        let def = definition(&dep)?;
        text.push('\n');
        text.push_str(SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(&dep);
        text.push('\n');
        text.push_str(def);
        let (dep_pkg, _) = dep.split_once('/')?;
        let mut more = dependencies(dep_pkg, def);
        more.reverse();
        seen.push(dep);
        todo.extend(more);
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometry_lists_every_nested_type_once() {
        let s = ros2msg("nav_msgs/msg/Odometry").unwrap();
        assert!(s.starts_with("std_msgs/Header header\nstring child_frame_id\n"));
        for dep in [
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: geometry_msgs/PoseWithCovariance",
            "MSG: geometry_msgs/Pose",
            "MSG: geometry_msgs/Point",
            "MSG: geometry_msgs/Quaternion",
            "MSG: geometry_msgs/TwistWithCovariance",
            "MSG: geometry_msgs/Twist",
            "MSG: geometry_msgs/Vector3",
        ] {
            assert_eq!(s.matches(&format!("{dep}\n")).count(), 1, "{dep} in\n{s}");
        }
        assert_eq!(s.matches(SEPARATOR).count(), 9);
    }

    #[test]
    fn every_message_type_has_a_complete_schema() {
        for t in convoi_msgs::msgs::type_names() {
            assert!(ros2msg(&t).is_some(), "{t}");
        }
        assert_eq!(ros2msg("sensor_msgs/msg/Imu"), None);
    }
}
