//! Goal semantics as a ROS navigation stack has them: when a goal is
//! reached (position and heading, [`checker`]), when the robot has stopped
//! making progress ([`progress`]), and how a speed limit scales the
//! velocity limits ([`speed_limit`]). Plain values on the pipeline clock.

pub mod checker;
pub mod progress;
pub mod speed_limit;

pub use checker::{GoalCheck, GoalChecker, rotate_in_place};
pub use progress::ProgressChecker;
pub use speed_limit::{SpeedLimit, SpeedLimitError};

#[cfg(test)]
mod tests;
