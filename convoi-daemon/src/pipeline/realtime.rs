//! The control step on a real clock: the thread that drives the robot.
//!
//! Each period ends at an absolute deadline on `CLOCK_MONOTONIC`
//! (`clock_nanosleep` with `TIMER_ABSTIME`); a late wake-up does not shift
//! the schedule, and periods missed entirely are skipped and counted, never
//! run in a burst. Once per period the thread reads the newest inputs from
//! the slots, plans, and writes the result to a latest-value mailbox (newest
//! wins): as soon as the period's first new scan lands
//! ([`super::scan_wake`], `realtime.wake_on_scan`), or at the deadline when
//! none came. In its loop it makes no DDS or tokio call, takes no lock, and
//! neither allocates nor frees (superseded inputs are freed by their
//! writers, see [`super::slots`]); it records its period error in a
//! lock-free histogram and bumps a heartbeat the systemd watchdog follows.

use super::control::{ControlLoop, ControlOutput};
use super::histogram::Histogram;
use super::mailbox::MailboxWriter;
use super::rt_sys;
use super::scan_wake::Woke;
use super::slots::InputSlots;
use convoi_core::time::Stamp;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One control step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Step number, from 1.
    pub seq: u64,
    /// The pipeline clock at the step (the stamps' clock).
    pub stamp: Stamp,
    /// What the step commanded.
    pub output: ControlOutput,
    /// How long the step took, ns.
    pub took_ns: u64,
    /// When the scan it planned on reached its slot.
    pub scan_received: Option<Instant>,
}

impl Default for StepOutput {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp: Stamp::ZERO,
            output: ControlOutput {
                command: Default::default(),
                status: super::control::ControlStatus::NoGoal,
                goal: None,
            },
            took_ns: 0,
            scan_received: None,
        }
    }
}

/// How the control thread asks to be scheduled.
#[derive(Debug, Clone, Default)]
pub struct RealtimeOptions {
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// SCHED_FIFO priority (1–99); 0 keeps the normal scheduler.
    pub priority: u8,
    /// CPUs the thread may run on (empty: any).
    pub cpus: Vec<usize>,
    /// Step when the period's first new scan lands, not only at deadlines.
    pub wake_on_scan: bool,
    /// Called first on the new thread (to register it with a profiler or,
    /// in tests, with a counting allocator).
    pub on_start: Option<fn()>,
}

/// What the kernel granted the control thread.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Granted {
    /// SCHED_FIFO at this priority, or why not (`None`: not asked for).
    pub fifo: Option<Result<u8, String>>,
    /// The CPU affinity, or why not (`None`: not asked for).
    pub affinity: Option<Result<Vec<usize>, String>>,
}

/// Counters and histograms of the running thread.
#[derive(Debug, Default)]
pub struct LoopStats {
    /// Periods run.
    pub cycles: AtomicU64,
    /// Steps run when a scan landed (the others ran at a deadline).
    pub scan_steps: AtomicU64,
    /// Scans that woke the thread stamped after its clock's now (left to
    /// the deadline's step).
    pub early_scans: AtomicU64,
    /// Periods skipped because the thread woke after their deadline had passed.
    pub missed: AtomicU64,
    /// Bumped once per period: the watchdog's sign of life.
    pub heartbeat: AtomicU64,
    /// Wake-up time minus deadline, ns.
    pub period_error: Histogram,
    /// Duration of the control step, ns.
    pub step_time: Histogram,
}

/// A running control thread.
pub struct ControlThread {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<ControlLoop>>,
    stats: Arc<LoopStats>,
    granted: Granted,
}

impl std::fmt::Debug for ControlThread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControlThread")
            .field("granted", &self.granted)
            .finish_non_exhaustive()
    }
}

/// Stack of the control thread; this much is touched before the first period.
const STACK: usize = 1 << 20;
const PREFAULT: usize = 256 << 10;

impl ControlThread {
    /// Starts `control` on its own thread. `clock` gives the time the inputs
    /// are stamped in (ROS time on the robot); `out` receives every step.
    pub fn spawn(
        mut control: ControlLoop,
        slots: Arc<InputSlots>,
        options: RealtimeOptions,
        clock: impl Fn() -> Stamp + Send + 'static,
        mut out: MailboxWriter<StepOutput>,
    ) -> std::io::Result<Self> {
        let period_ns = (1e9 / options.rate_hz.clamp(0.1, 10_000.0)) as i64;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(LoopStats::default());
        let (granted_tx, granted_rx) = std::sync::mpsc::sync_channel(1);
        let (flag, st) = (stop.clone(), stats.clone());
        let handle = std::thread::Builder::new()
            .name("convoi-control".into())
            .stack_size(STACK)
            .spawn(move || {
                if let Some(f) = options.on_start {
                    f();
                }
                let granted = Granted {
                    fifo: (options.priority > 0).then(|| {
                        rt_sys::set_fifo(options.priority)
                            .map(|()| options.priority)
                            .map_err(|e| e.to_string())
                    }),
                    affinity: (!options.cpus.is_empty()).then(|| {
                        rt_sys::set_affinity(&options.cpus)
                            .map(|()| options.cpus.clone())
                            .map_err(|e| e.to_string())
                    }),
                };
                let _ = granted_tx.send(granted);
                rt_sys::prefault_stack::<PREFAULT>();
                let wake_on_scan = options.wake_on_scan && slots.scan_wake.register_current();
                run_loop(
                    &mut control,
                    &slots,
                    period_ns,
                    wake_on_scan,
                    &clock,
                    &mut out,
                    &flag,
                    &st,
                );
                control
            })?;
        let granted = granted_rx
            .recv_timeout(Duration::from_secs(5))
            .unwrap_or(Granted {
                fifo: Some(Err("the control thread did not report".into())),
                affinity: None,
            });
        Ok(Self {
            stop,
            handle: Some(handle),
            stats,
            granted,
        })
    }

    /// What the kernel granted.
    pub fn granted(&self) -> &Granted {
        &self.granted
    }

    /// The thread's counters (shared; they keep counting).
    pub fn stats(&self) -> Arc<LoopStats> {
        self.stats.clone()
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

/// The periodic loop; nothing in it allocates, frees, locks or blocks
/// (other than the wait for a scan or the next deadline).
#[allow(clippy::too_many_arguments)]
fn run_loop(
    control: &mut ControlLoop,
    slots: &InputSlots,
    period_ns: i64,
    wake_on_scan: bool,
    clock: &dyn Fn() -> Stamp,
    out: &mut MailboxWriter<StepOutput>,
    stop: &AtomicBool,
    stats: &LoopStats,
) {
    let mut deadline = rt_sys::monotonic_ns() + period_ns;
    let mut seq = 0;
    let mut seen_scan = slots.scan_wake.seq();
    // This period's step has run (on a scan): the deadline only ends it.
    let mut stepped = false;
    while !stop.load(Ordering::Relaxed) {
        let woke_by = if wake_on_scan && !stepped {
            slots
                .scan_wake
                .wait_until(seen_scan, deadline, rt_sys::monotonic_ns)
        } else {
            rt_sys::sleep_until_ns(deadline);
            Woke::Deadline
        };
        let woke = rt_sys::monotonic_ns();
        let stamp = clock();
        let step_now = match woke_by {
            Woke::Scan => {
                seen_scan = slots.scan_wake.seq();
                // A scan stamped after this clock's now (sim time: the scan
                // came before the /clock of its instant) would be stale to
                // the step; the deadline's step plans on it instead.
                if slots
                    .scan
                    .load()
                    .as_deref()
                    .is_some_and(|scan| scan.stamp > stamp)
                {
                    stats.early_scans.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
                stepped = true;
                stats.scan_steps.fetch_add(1, Ordering::Relaxed);
                true
            }
            Woke::Deadline => {
                stats
                    .period_error
                    .record(u64::try_from(woke - deadline).unwrap_or(0));
                !std::mem::replace(&mut stepped, false)
            }
        };
        let mut done = woke;
        if step_now {
            seen_scan = slots.scan_wake.seq();
            let output = control.step(stamp, slots);
            done = rt_sys::monotonic_ns();
            let took_ns = u64::try_from(done - woke).unwrap_or(0);
            stats.step_time.record(took_ns);
            seq += 1;
            out.write(StepOutput {
                seq,
                stamp,
                output,
                took_ns,
                scan_received: control.last_scan_received(),
            });
        }
        if woke_by == Woke::Scan {
            continue;
        }
        stats.cycles.fetch_add(1, Ordering::Relaxed);
        stats.heartbeat.fetch_add(1, Ordering::Release);
        deadline += period_ns;
        if deadline <= done {
            // Woke (or finished) after the next deadline: skip the periods
            // that are gone instead of running them back to back.
            let behind = (done - deadline) / period_ns + 1;
            stats.missed.fetch_add(behind as u64, Ordering::Relaxed);
            deadline += behind * period_ns;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::mailbox::{MailboxReader, mailbox};
    use crate::pipeline::slots::Odometry;
    use convoi_core::config::parse_platform;
    use convoi_core::frames::Pose2;
    use convoi_core::synthetic::{LidarModel, corridor, scan};

    /// The default platform's control loop on a thread at 2 Hz (a deadline
    /// step comes 0.5 s after the last) with `wake_on_scan`, on a clock from
    /// now.
    fn spawn_waking_at_2_hz(
        slots: &Arc<InputSlots>,
    ) -> (
        ControlThread,
        MailboxReader<StepOutput>,
        impl Fn() -> Stamp + Copy,
    ) {
        let platform = parse_platform("").expect("defaults are valid");
        let epoch = Instant::now();
        let clock = move || Stamp(epoch.elapsed().as_nanos() as i64);
        let (writer, reader) = mailbox(StepOutput::default());
        let thread = ControlThread::spawn(
            ControlLoop::new(&platform),
            slots.clone(),
            RealtimeOptions {
                rate_hz: 2.0,
                wake_on_scan: true,
                ..RealtimeOptions::default()
            },
            clock,
            writer,
        )
        .unwrap();
        (thread, reader, clock)
    }

    /// With `wake_on_scan`, a scan landing mid-period is planned on at once
    /// (a step on the scan's wake, not the deadline's), and more scans in
    /// the same period do not add steps: at most one per period.
    #[test]
    fn a_scan_wakes_one_step_per_period() {
        let slots = Arc::new(InputSlots::default());
        let (thread, mut reader, clock) = spawn_waking_at_2_hz(&slots);
        let room = corridor(1.5);
        let lidar = LidarModel::full_circle(360);
        let odom = Odometry {
            pose: Pose2::default(),
            v: 0.0,
            w: 0.0,
        };
        slots.put_odom(clock(), odom);
        slots.put_goal(clock(), (8.0, 0.0));
        let stats = thread.stats();
        // A scan now and then until one has woken a step (one put before
        // the thread waits would be planned on at the deadline): at most 3 s.
        let deadline = Instant::now() + Duration::from_secs(3);
        let mut first = None;
        while stats.scan_steps.load(Ordering::Relaxed) == 0 && Instant::now() < deadline {
            slots.put_scan(clock(), scan(&room, Pose2::default(), &lidar));
            std::thread::sleep(Duration::from_millis(20));
        }
        while first.is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(2));
            first = reader.take().copied();
        }
        assert!(
            stats.scan_steps.load(Ordering::Relaxed) >= 1,
            "no scan woke a step"
        );
        let first = first.expect("no step in 3 s");
        assert!(first.scan_received.is_some());
        // A burst of scans: each period still steps once.
        for _ in 0..20 {
            slots.put_scan(clock(), scan(&room, Pose2::default(), &lidar));
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(1200));
        let mut last = first.seq;
        while let Some(s) = reader.take() {
            last = s.seq;
        }
        let periods = stats.cycles.load(Ordering::Relaxed);
        assert!(
            last <= periods + 1,
            "{last} steps in {periods} periods (and the one running)"
        );
        assert!(thread.stop().is_some());
    }

    /// A scan stamped after the thread's clock (sim time: before the /clock
    /// of its instant) does not make a step on its wake: that step would
    /// find it stale and stop the robot.
    #[test]
    fn a_scan_from_the_clocks_future_waits_for_the_deadline() {
        let slots = Arc::new(InputSlots::default());
        let (thread, _reader, clock) = spawn_waking_at_2_hz(&slots);
        let stats = thread.stats();
        // Scans 10 s ahead, until one has woken the thread (one put before
        // the thread waits would not wake it): at most 3 s.
        let room = corridor(1.5);
        let lidar = LidarModel::full_circle(360);
        let deadline = Instant::now() + Duration::from_secs(3);
        while stats.early_scans.load(Ordering::Relaxed) == 0 && Instant::now() < deadline {
            let ahead = Stamp(clock().0 + 10_000_000_000);
            slots.put_scan(ahead, scan(&room, Pose2::default(), &lidar));
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(stats.early_scans.load(Ordering::Relaxed) >= 1);
        assert_eq!(stats.scan_steps.load(Ordering::Relaxed), 0);
        assert!(thread.stop().is_some());
    }

    #[test]
    fn runs_on_a_timer_and_stops_when_inputs_go_stale() {
        let platform = parse_platform("").expect("defaults are valid");
        let slots = Arc::new(InputSlots::default());
        let epoch = Instant::now();
        let clock = move || Stamp(epoch.elapsed().as_nanos() as i64);
        slots.put_scan(
            Stamp::from_secs_f64(0.0),
            scan(
                &corridor(1.5),
                Pose2::default(),
                &LidarModel::full_circle(360),
            ),
        );
        slots.put_odom(
            Stamp::from_secs_f64(0.0),
            Odometry {
                pose: Pose2::default(),
                v: 0.2,
                w: 0.0,
            },
        );
        slots.put_goal(Stamp::from_secs_f64(0.0), (8.0, 0.0));
        let (writer, mut reader) = mailbox(StepOutput::default());
        let thread = ControlThread::spawn(
            ControlLoop::new(&platform),
            slots.clone(),
            RealtimeOptions {
                rate_hz: 50.0,
                ..RealtimeOptions::default()
            },
            clock,
            writer,
        )
        .unwrap();
        // Bounded: at most 2 s of wall time.
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut moving = 0;
        let mut stale_at = None;
        let mut last_seq = 0;
        while Instant::now() < deadline && stale_at.is_none() {
            std::thread::sleep(Duration::from_millis(5));
            if let Some(s) = reader.take() {
                assert!(s.seq > last_seq, "the mailbox went back in time");
                last_seq = s.seq;
                if s.output.command.v > 0.0 {
                    moving += 1;
                }
                // No new scan arrives: after stale_after (0.5 s) the step stops the robot.
                if s.output.command.v == 0.0 && s.stamp.as_secs_f64() > 0.5 {
                    assert_eq!(
                        s.output.status,
                        crate::pipeline::control::ControlStatus::Stale(
                            crate::pipeline::control::StaleInput::Scan
                        )
                    );
                    stale_at = Some(s.stamp.as_secs_f64());
                }
            }
        }
        assert!(moving >= 3, "planned {moving} moving steps");
        assert!(stale_at.is_some(), "the stale scan never stopped the robot");
        let stats = thread.stats();
        // It keeps cycling after the stop. Under load a period can be missed
        // (no cycle for it), so wait for the count rather than time it:
        // at most 3 s more of wall time.
        let deadline = Instant::now() + Duration::from_secs(3);
        while stats.cycles.load(Ordering::Relaxed) < 25 && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(stats.cycles.load(Ordering::Relaxed) >= 25);
        assert!(stats.period_error.count() >= 25);
        assert!(thread.stop().is_some());
    }
}
