//! The control step on a wall-clock timer, for the robot side of the seam.
//!
//! The thread owns its [`ControlLoop`]; each period it reads the newest inputs
//! from the slots, plans, and hands the twist off through a bounded channel
//! with `try_send` (a slow consumer loses old twists, the control thread never
//! waits). It sleeps until the next period on a fixed schedule, so a late step
//! does not shift the ones after it.

use super::control::{ControlLoop, ControlOutput};
use super::slots::InputSlots;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One control step's result with the clock time it was computed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped {
    /// Clock time of the step, seconds.
    pub t: f64,
    /// What the step commanded.
    pub output: ControlOutput,
    /// How long the step took.
    pub took: Duration,
}

/// A running control thread.
pub struct ControlThread {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<ControlLoop>>,
    /// Twists as they are computed (bounded; old ones are dropped when full).
    pub outputs: Receiver<Stamped>,
}

impl ControlThread {
    /// Starts `control` at `rate_hz` on its own thread. `clock` gives the time
    /// the inputs are stamped in (ROS time on the robot), seconds.
    pub fn spawn(
        mut control: ControlLoop,
        slots: Arc<InputSlots>,
        rate_hz: f64,
        clock: impl Fn() -> f64 + Send + 'static,
    ) -> std::io::Result<Self> {
        let period = Duration::from_secs_f64(1.0 / rate_hz.clamp(0.1, 1000.0));
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx): (SyncSender<Stamped>, Receiver<Stamped>) = sync_channel(64);
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("convoi-control".into())
            .spawn(move || {
                let mut next = Instant::now();
                while !flag.load(Ordering::Relaxed) {
                    let started = Instant::now();
                    let t = clock();
                    let output = control.step(t, &slots);
                    let item = Stamped {
                        t,
                        output,
                        took: started.elapsed(),
                    };
                    if let Err(TrySendError::Disconnected(_)) = tx.try_send(item) {
                        break;
                    }
                    next += period;
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    } else {
                        // Overran: start the next period now rather than catching up in a burst.
                        next = now;
                    }
                }
                control
            })?;
        Ok(Self {
            stop,
            handle: Some(handle),
            outputs: rx,
        })
    }

    /// Stops the thread and returns its control loop.
    pub fn stop(mut self) -> Option<ControlLoop> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().and_then(|h| h.join().ok())
    }
}

impl Drop for ControlThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::slots::Odometry;
    use convoi_core::config::parse_platform;
    use convoi_core::frames::Pose2;
    use convoi_core::synthetic::{LidarModel, corridor, scan};

    #[test]
    fn runs_on_a_timer_and_stops_when_inputs_go_stale() {
        let platform = parse_platform("").expect("defaults are valid");
        let slots = Arc::new(InputSlots::default());
        let epoch = Instant::now();
        let clock = move || epoch.elapsed().as_secs_f64();
        slots.put_scan(
            0.0,
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(360),
            ),
        );
        slots.put_odom(
            0.0,
            Odometry {
                pose: Pose2::default(),
                v: 0.2,
                w: 0.0,
            },
        );
        slots.put_goal(0.0, (8.0, 0.0));
        let thread =
            ControlThread::spawn(ControlLoop::new(&platform), slots.clone(), 50.0, clock).unwrap();
        // Bounded: at most 2 s of wall time.
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut moving = 0;
        let mut stale = 0;
        while Instant::now() < deadline && stale == 0 {
            if let Ok(s) = thread.outputs.recv_timeout(Duration::from_millis(200)) {
                if s.output.command.v > 0.0 {
                    moving += 1;
                }
                // No new scan arrives: after stale_after (0.5 s) the step stops the robot.
                if s.t > 0.6 && s.output.command.v == 0.0 {
                    stale += 1;
                }
            }
        }
        assert!(moving >= 3, "planned {moving} moving steps");
        assert_eq!(stale, 1, "the stale scan never stopped the robot");
        assert!(thread.stop().is_some());
    }
}
