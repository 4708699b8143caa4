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

/// Subscribes `/clock` (best effort, depth 1, as rclcpp's time source: it
/// matches reliable and best-effort publishers) and makes it ROS time.
pub fn subscribe_clock(
    node: &mut convoi_ros::node::RosNode,
    rt: &tokio::runtime::Handle,
) -> Result<(), convoi_ros::node::NodeError> {
    use futures::StreamExt;
    let sub =
        node.subscribe::<convoi_ros::msgs::Clock>("/clock", convoi_ros::node::Qos::SensorData)?;
    use_sim_time();
    let task = rt.spawn(async move {
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        let (mut first, mut backwards) = (true, false);
        while let Some(item) = stream.next().await {
            let Ok((msg, _)) = item else { continue };
            let t = Stamp(i64::from(msg.clock.sec) * 1_000_000_000 + i64::from(msg.clock.nanosec));
            if !set_sim_now(t) && !backwards {
                backwards = true;
                tracing::warn!("/clock went back to {:.3} s: kept at the newest (a bag played again? restart convoi)", t.as_secs_f64());
            }
            if first {
                first = false;
                tracing::info!("sim time: first /clock at {:.3} s", t.as_secs_f64());
            }
        }
    });
    node.adopt(task);
    Ok(())
}

/// Seconds between an input's stamps and the clock in use beyond which
/// they are said to be on another clock.
pub const CLOCK_MISMATCH_S: f64 = 5.0;

/// Says once in a while when an input's stamps are on another clock than
/// the one in use: the cause of "no recent scan" when a simulator stamps
/// with sim time and `ros.use_sim_time` is off, or the other way round.
#[derive(Debug)]
pub struct StampCheck {
    limit: super::log_once::RateLimit,
}

impl Default for StampCheck {
    fn default() -> Self {
        Self {
            limit: super::log_once::RateLimit::new(std::time::Duration::from_secs(30)),
        }
    }
}

impl StampCheck {
    /// The warning for an input stamped `stamp` when ROS time is `now`, if any.
    pub fn mismatch(input: &str, stamp: Stamp, now: Stamp, sim: bool) -> Option<String> {
        let offset = now.seconds_since(stamp);
        if offset.abs() <= CLOCK_MISMATCH_S {
            return None;
        }
        let (clock, hint) = if sim {
            if sim_now().is_none() {
                return Some(format!(
                    "{input} stamps are ignored until the first /clock (ros.use_sim_time = true): is the simulator publishing /clock?"
                ));
            }
            (
                "sim time (/clock)",
                "a driver stamping with the system clock? set ros.use_sim_time = false",
            )
        } else {
            (
                "the system clock",
                "a simulator's clock? set ros.use_sim_time = true",
            )
        };
        let side = if offset > 0.0 { "behind" } else { "ahead of" };
        Some(format!(
            "{input} stamps are {:.3e} s {side} {clock}: {hint}",
            offset.abs()
        ))
    }

    /// Warns (at most every 30 s) when `stamp` is on another clock.
    pub fn check(&self, input: &str, stamp: Stamp) {
        if let Some(text) = Self::mismatch(input, stamp, ros_now(), sim_time())
            && self.limit.ready().is_some()
        {
            tracing::warn!(input, "{text}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_on_another_clock_are_named_with_the_offset_and_the_likely_cause() {
        let now = Stamp(1_800_000_000_000_000_000);
        assert_eq!(
            StampCheck::mismatch("scan", Stamp(now.0 - 1_000_000_000), now, false),
            None
        );
        let text = StampCheck::mismatch("scan", Stamp(42_000_000_000), now, false).unwrap();
        assert_eq!(
            text,
            "scan stamps are 1.800e9 s behind the system clock: a simulator's clock? set ros.use_sim_time = true"
        );
    }
}
