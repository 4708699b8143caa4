//! The newest inputs and the current reference path, shared without locks.
//!
//! Writers (the I/O side, the reference task) swap in a new `Arc`; the control
//! step only loads, which neither blocks nor allocates. A superseded value is
//! kept by the writer's side until no reader holds it any more and is freed
//! there ([`Retired`]), so the control thread never frees memory either: a
//! guard it drops is never the last reference.

use arc_swap::ArcSwapOption;
use convoi_core::frames::Pose2;
pub use convoi_core::odometry::Odometry;
use convoi_core::odometry::{HistoryGap, Jump, JumpGuard, OdometryHistory};
use convoi_core::reference::ReferencePath;
use convoi_core::scan::LaserScan;
use convoi_core::time::Stamp;
use image::RgbImage;
use std::any::Any;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

/// A value with the time it was measured (the message header's stamp, on the
/// side's clock: sim time in the simulator, ROS time on the robot) and when
/// it reached the pipeline (this process's monotonic clock).
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped<T> {
    /// Measurement time.
    pub stamp: Stamp,
    /// When it was put into its slot.
    pub received: Instant,
    /// The value.
    pub value: T,
}

/// A goal in the odom frame, as the control step drives to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Position, odom frame, metres.
    pub position: (f64, f64),
    /// Heading to turn to at the position, odom frame, radians (`None`: any).
    pub yaw: Option<f64>,
    /// Which goal: a new number whenever a different goal is put, the same
    /// while one goal is re-transformed into odom period after period.
    pub id: u64,
}

/// Odometry poses kept for looking up the pose at an image's stamp: 10 s at 50 Hz.
const ODOMETRY_HISTORY: usize = 512;

/// Every input of the pipeline, newest value each.
#[derive(Debug)]
pub struct InputSlots {
    /// The newest laser scan (lidar frame).
    pub scan: ArcSwapOption<Stamped<LaserScan>>,
    /// The newest odometry.
    pub odom: ArcSwapOption<Stamped<Odometry>>,
    /// The newest camera image (rectified RGB).
    pub image: ArcSwapOption<Stamped<RgbImage>>,
    /// The goal, odom frame.
    pub goal: ArcSwapOption<Stamped<Goal>>,
    /// A cap on |v| below the platform's (`speed_limit`), m/s, as f64 bits;
    /// not finite: none.
    speed_cap: AtomicU64,
    /// The number of the last goal given out.
    goal_ids: AtomicU64,
    /// The reference path the planner follows (odom frame), if any: the
    /// reference task's (the VLM's answers, extrapolated).
    pub reference: ArcSwapOption<ReferencePath>,
    /// The route of a `follow_path` goal (odom frame): the reference path
    /// while the reference task has none.
    pub route: ArcSwapOption<ReferencePath>,
    /// The odometry jump every odometry message so far has not settled
    /// from, if any ([`JumpGuard`] on each message as it is put).
    pub odom_jump: ArcSwapOption<Jump>,
    /// Recent odometry poses and the jump rule (never touched by the control step).
    history: Mutex<(OdometryHistory, JumpGuard)>,
    retired: Retired,
    /// Counts the scans put and wakes the control thread on each.
    pub scan_wake: super::scan_wake::ScanWake,
}

impl Default for InputSlots {
    /// Slots for the default platform's `robot.max_linear_velocity`.
    fn default() -> Self {
        Self::new(convoi_core::config::RobotSection::default().max_linear_velocity)
    }
}

fn stamped<T>(stamp: Stamp, value: T) -> Arc<Stamped<T>> {
    Arc::new(Stamped {
        stamp,
        received: Instant::now(),
        value,
    })
}

impl InputSlots {
    /// Empty slots for a robot that drives at most `max_linear_velocity` m/s
    /// (odometry that moves faster is a jump).
    pub fn new(max_linear_velocity: f64) -> Self {
        Self {
            scan: ArcSwapOption::empty(),
            odom: ArcSwapOption::empty(),
            image: ArcSwapOption::empty(),
            goal: ArcSwapOption::empty(),
            speed_cap: AtomicU64::new(f64::INFINITY.to_bits()),
            goal_ids: AtomicU64::new(0),
            reference: ArcSwapOption::empty(),
            route: ArcSwapOption::empty(),
            odom_jump: ArcSwapOption::empty(),
            history: Mutex::new((
                OdometryHistory::new(ODOMETRY_HISTORY),
                JumpGuard::new(max_linear_velocity),
            )),
            retired: Retired::default(),
            scan_wake: Default::default(),
        }
    }

    /// Publishes a scan.
    pub fn put_scan(&self, stamp: Stamp, scan: LaserScan) {
        self.retired
            .keep(self.scan.swap(Some(stamped(stamp, scan))));
        self.scan_wake.notify();
    }

    /// Publishes odometry (and records its pose in the history); checks it
    /// against the message before ([`JumpGuard`]) and publishes the verdict in
    /// [`odom_jump`](Self::odom_jump) first, when it changed.
    pub fn put_odom(&self, stamp: Stamp, odom: Odometry) {
        let jump = {
            let mut held = self.history.lock().unwrap_or_else(PoisonError::into_inner);
            held.0.push(stamp, odom.pose);
            held.1.observe(stamp, odom.pose)
        };
        if self.odom_jump.load().as_deref().copied() != jump {
            self.retired.keep(self.odom_jump.swap(jump.map(Arc::new)));
        }
        self.retired
            .keep(self.odom.swap(Some(stamped(stamp, odom))));
    }

    /// Publishes a camera image.
    pub fn put_image(&self, stamp: Stamp, image: RgbImage) {
        self.retired
            .keep(self.image.swap(Some(stamped(stamp, image))));
    }

    /// Sets a goal position (odom frame, any heading); a new goal unless
    /// it is the position of the goal before.
    pub fn put_goal(&self, stamp: Stamp, goal: (f64, f64)) {
        let id = match self.goal.load().as_deref() {
            Some(g) if g.value.position == goal && g.value.yaw.is_none() => g.value.id,
            _ => self.new_goal_id(),
        };
        self.put_goal_pose(
            stamp,
            Goal {
                position: goal,
                yaw: None,
                id,
            },
        );
    }

    /// A number for a new goal, never given out before by these slots.
    pub fn new_goal_id(&self) -> u64 {
        self.goal_ids.fetch_add(1, Ordering::Relaxed) + 1
    }

    /// Sets the goal (odom frame) with its number (from [`new_goal_id`](Self::new_goal_id)
    /// for a new goal; the old number for the same goal re-transformed).
    pub fn put_goal_pose(&self, stamp: Stamp, goal: Goal) {
        self.retired
            .keep(self.goal.swap(Some(stamped(stamp, goal))));
    }

    /// Replaces (or with `None` clears) the route.
    pub fn put_route(&self, route: Option<ReferencePath>) {
        self.retired.keep(self.route.swap(route.map(Arc::new)));
    }

    /// Caps |v| at `cap` m/s from the next control step on (`None`: the platform's limits).
    pub fn put_speed_cap(&self, cap: Option<f64>) {
        let bits = cap
            .filter(|c| c.is_finite() && *c >= 0.0)
            .unwrap_or(f64::INFINITY);
        self.speed_cap.store(bits.to_bits(), Ordering::Relaxed);
    }

    /// The speed cap in force, m/s.
    pub fn speed_cap(&self) -> Option<f64> {
        Some(f64::from_bits(self.speed_cap.load(Ordering::Relaxed))).filter(|c| c.is_finite())
    }

    /// Clears the goal: the robot stands still.
    pub fn clear_goal(&self) {
        self.retired.keep(self.goal.swap(None));
    }

    /// Replaces (or with `None` clears) the reference path.
    pub fn put_reference(&self, path: Option<ReferencePath>) {
        self.retired.keep(self.reference.swap(path.map(Arc::new)));
    }

    /// The odometry pose at `stamp`, interpolated in the recent history;
    /// up to `tolerance` seconds past the newest odometry give the newest pose.
    pub fn pose_at(&self, stamp: Stamp, tolerance: f64) -> Result<Pose2, HistoryGap> {
        self.history
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .0
            .pose_at(stamp, (tolerance * 1e9) as i64)
    }

    /// Superseded values still held by a reader (for tests and diagnostics).
    pub fn retired_held(&self) -> usize {
        self.retired.sweep()
    }
}

/// Superseded slot values, kept until their last reader is gone and then
/// freed by the next writer.
#[derive(Default)]
struct Retired(Mutex<Vec<Arc<dyn Any + Send + Sync>>>);

impl std::fmt::Debug for Retired {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Retired").finish_non_exhaustive()
    }
}

impl Retired {
    /// Keeps `old` (just swapped out of a slot) and frees what nobody holds.
    fn keep<T: Send + Sync + 'static>(&self, old: Option<Arc<T>>) {
        let mut held = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        // After the swap arc-swap has turned every reader's borrow of `old` into
        // a counted reference, so a count of 1 (ours) means nobody reads it.
        held.retain(|a| Arc::strong_count(a) > 1);
        if let Some(old) = old {
            held.push(old);
        }
    }

    /// Frees what nobody holds; returns how many are still held.
    fn sweep(&self) -> usize {
        let mut held = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        held.retain(|a| Arc::strong_count(a) > 1);
        held.len()
    }
}
