//! Simulator scenarios written by the tests themselves.

/// An empty square room of side `2 × half` metres around the origin, walled
/// all round, the robot at its centre facing +x and the goal `goal_x`
/// metres ahead on the x axis.
pub fn empty_room(name: &str, description: &str, half: f64, goal_x: f64) -> String {
    let h = half;
    format!(
        r#"
name = "{name}"
family = "corridor"
description = "{description}"
ceiling = 2.8
start = {{ x = 0.0, y = 0.0, yaw_deg = 0.0 }}
goal = {{ x = {goal_x:.1}, y = 0.0 }}
reference_route = [[0.0, 0.0], [{goal_x:.1}, 0.0]]

[[region]]
name = "floor"
terrain = "indoor_floor"
context = "corridor"
polygon = [[-{h:.1}, -{h:.1}], [{h:.1}, -{h:.1}], [{h:.1}, {h:.1}], [-{h:.1}, {h:.1}]]

[[wall]]
points = [[-{h:.1}, -{h:.1}], [{h:.1}, -{h:.1}], [{h:.1}, {h:.1}], [-{h:.1}, {h:.1}], [-{h:.1}, -{h:.1}]]
height = 2.8
"#
    )
}
