//! ROS 2 actions: a server the daemon drives from synchronous code
//! ([`ActionServer`], made by [`RosNode::action_server`](crate::node::RosNode::action_server)),
//! following the action protocol of rcl_action / rclcpp_action: the
//! `_action/send_goal`, `_action/cancel_goal` and `_action/get_result`
//! services, the `_action/feedback` and `_action/status` topics, with
//! rcl_action's default QoS ([`default_qos`]).
//!
//! The daemon's goal manager, called every control period:
//!
//! ```text
//! let server = node.action_server::<NavigateToPose>("navigate_to_pose", |goal| check(goal))?;
//! server.spawn(runtime.handle())?;
//! // every period:
//! while let Some(event) = server.poll_event() {
//!     match event {
//!         ActionEvent::NewGoal { id, goal } => {
//!             // Preemption, as Nav2: the goal executing so far aborts, empty result.
//!             if let Some(old) = current.replace(id) { server.abort(old, Default::default())?; }
//!         }
//!         ActionEvent::CancelRequested { id } => { stop(); server.canceled(id, partial_result)?; }
//!     }
//! }
//! server.feedback(id, feedback)?;            // while it runs
//! server.succeed(id, result)?;               // or abort(id, result)
//! ```

pub mod goals;
mod requests;
mod server;
pub mod wire;

pub use goals::{GoalEnd, GoalId, GoalState};
pub use server::{
    ActionCounters, ActionError, ActionEvent, ActionServer, ActionServerOptions, GoalDecider,
    default_qos,
};
pub use wire::Wire;
