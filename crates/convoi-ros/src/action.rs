//! ROS 2 actions: a server the daemon drives from synchronous code
//! ([`ActionServer`], made by [`RosNode::action_server`](crate::node::RosNode::action_server)),
//! following the action protocol of rcl_action / rclcpp_action: the
//! `_action/send_goal`, `_action/cancel_goal` and `_action/get_result`
//! services, the `_action/feedback` and `_action/status` topics, with
//! rcl_action's default QoS ([`default_qos`]).

pub mod goals;
mod server;
pub mod wire;

pub use goals::{GoalEnd, GoalId, GoalState};
pub use server::{
    ActionCounters, ActionError, ActionEvent, ActionServer, ActionServerOptions, GoalDecider,
    default_qos,
};
pub use wire::Wire;
