//! ROS 2 actions as types: an action names its package and its three
//! messages (goal, result, feedback). The protocol's wrappers around them
//! (`_SendGoal`, `_GetResult`, `_FeedbackMessage` with the goal's UUID) are
//! the DDS node's business (convoi-ros, with ros2-client).

use super::RosMessage;

/// A ROS 2 action type: its package and name, and its three messages.
pub trait RosAction: 'static {
    /// The package, e.g. `nav2_msgs`.
    const PACKAGE: &'static str;
    /// The action, e.g. `NavigateToPose`.
    const NAME: &'static str;
    /// `<Name>_Goal`.
    type Goal: RosMessage + Clone + Send + Sync;
    /// `<Name>_Result`.
    type Result: RosMessage + Clone + Send + Sync + Default;
    /// `<Name>_Feedback`.
    type Feedback: RosMessage + Clone + Send + Sync;
}

/// `nav2_msgs/action/NavigateToPose`: the action's name as `ros2 action`
/// and the rmw give it (`package/action/Name`).
pub fn action_type_name<A: RosAction>() -> String {
    format!("{}/action/{}", A::PACKAGE, A::NAME)
}

/// Declares the goal, result and feedback types of one action as
/// `RosMessage`s named `<Name>_Goal` etc. in `package/action/`, with their
/// sections of the `.action` file as definitions, and the action type.
macro_rules! ros_action {
    ($action:ident => $pkg:literal / $name:literal {
        goal: $goal:ty = $goal_def:literal,
        result: $result:ty = $result_def:literal,
        feedback: $feedback:ty = $feedback_def:literal $(,)?
    }) => {
        impl $crate::msgs::RosMessage for $goal {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = concat!($name, "_Goal");
            const DEFINITION: &'static str = $goal_def;
            const INTERFACE: &'static str = "action";
        }
        impl $crate::msgs::RosMessage for $result {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = concat!($name, "_Result");
            const DEFINITION: &'static str = $result_def;
            const INTERFACE: &'static str = "action";
        }
        impl $crate::msgs::RosMessage for $feedback {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = concat!($name, "_Feedback");
            const DEFINITION: &'static str = $feedback_def;
            const INTERFACE: &'static str = "action";
        }
        impl $crate::msgs::RosAction for $action {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            type Goal = $goal;
            type Result = $result;
            type Feedback = $feedback;
        }
    };
}
pub(crate) use ros_action;
