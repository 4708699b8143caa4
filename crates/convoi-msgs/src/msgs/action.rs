//! ROS 2 action types: an action is named like a message and made of three
//! messages (goal, result, feedback).

use super::RosMessage;

/// A ROS 2 action type: its package and name, and its three messages.
pub trait RosAction: 'static {
    const PACKAGE: &'static str; // "nav2_msgs"
    const NAME: &'static str; // "NavigateToPose"
    type Goal: RosMessage + Clone + Send + Sync;
    type Result: RosMessage + Clone + Send + Sync + Default;
    type Feedback: RosMessage + Clone + Send + Sync;
}
