//! ROS time for the robot side: the system clock, or with
//! `ros.use_sim_time` the newest `/clock` (`rosgraph_msgs/Clock`, from
//! Gazebo or `ros2 bag play --clock`), as an rclcpp node's ROS time source.
//! Before the first `/clock` sim time is 0, so every input stamped by the
//! simulator is "from the future" and not trusted: the robot stands.
//! The control period stays on the monotonic clock either way.

use convoi_core::time::Stamp;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};

static USE_SIM_TIME: AtomicBool = AtomicBool::new(false);
static SIM_NOW: AtomicI64 = AtomicI64::new(0);

/// Makes `/clock` this process's ROS time (`ros.use_sim_time = true`).
pub fn use_sim_time() {
    USE_SIM_TIME.store(true, Ordering::Release);
}

/// Whether ROS time is sim time.
pub fn sim_time() -> bool {
    USE_SIM_TIME.load(Ordering::Acquire)
}

/// A `/clock` message: sim time is now `t` (it never runs backwards here;
/// a clock that jumps back, a bag played again, is logged by the caller).
pub fn set_sim_now(t: Stamp) -> bool {
    SIM_NOW.fetch_max(t.0, Ordering::AcqRel) <= t.0
}

/// The newest `/clock`, `None` before the first.
pub fn sim_now() -> Option<Stamp> {
    Some(Stamp(SIM_NOW.load(Ordering::Acquire))).filter(|s| s.0 > 0)
}

/// ROS time: sim time under `use_sim_time` (0 before the first `/clock`),
/// else the system clock, as the robot's other nodes stamp with it. Never
/// blocks or allocates (the control thread reads it every period).
pub fn ros_now() -> Stamp {
    if sim_time() {
        return Stamp(SIM_NOW.load(Ordering::Acquire));
    }
    wall_now()
}

/// The system clock as a stamp.
pub fn wall_now() -> Stamp {
    match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        Ok(d) => Stamp(d.as_nanos() as i64),
        Err(_) => Stamp::ZERO,
    }
}
