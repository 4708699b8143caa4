//! On the real-time control thread, in its loop, nothing is allocated and
//! nothing is freed — while the I/O side swaps in new scans, odometry and
//! reference paths from another thread (its own test binary: the counting
//! allocator is process-wide and this file holds one test).

use convoi_core::config::parse_platform;
use convoi_core::frames::Pose2;
use convoi_core::reference::ReferencePath;
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use convoi_core::time::Stamp;
use convoi_daemon::pipeline::control::ControlLoop;
use convoi_daemon::pipeline::mailbox::mailbox;
use convoi_daemon::pipeline::realtime::{ControlThread, RealtimeOptions, StepOutput};
use convoi_daemon::pipeline::slots::{InputSlots, Odometry};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static FREES: AtomicUsize = AtomicUsize::new(0);
/// Counting is on (after the warm-up).
static COUNTING: AtomicBool = AtomicBool::new(false);
thread_local! {
    /// This thread is the control thread.
    static CONTROL: Cell<bool> = const { Cell::new(false) };
}

fn counted() -> bool {
    COUNTING.load(Ordering::SeqCst) && CONTROL.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counted() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if counted() {
            FREES.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counted() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn mark_control_thread() {
    CONTROL.with(|c| c.set(true));
}

#[test]
fn control_thread_neither_allocates_nor_frees_while_inputs_change() {
    let platform = parse_platform(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/turtlebot2.toml"
        ))
        .unwrap(),
    )
    .unwrap();
    let slots = Arc::new(InputSlots::default());
    let scans: Vec<_> = (0..4)
        .map(|i| {
            scan(
                &corridor_with_people(),
                Pose2::new(0.05 * i as f64, 0.0, 0.0),
                &LidarModel::full_circle(720),
            )
        })
        .collect();
    let epoch = Instant::now();
    let clock = move || Stamp(epoch.elapsed().as_nanos() as i64);
    let now = move || Stamp(epoch.elapsed().as_nanos() as i64);
    slots.put_goal(now(), (8.0, 0.0));
    let feed = |i: usize| {
        slots.put_scan(now(), scans[i % scans.len()].clone());
        slots.put_odom(
            now(),
            Odometry {
                pose: Pose2::new(0.01 * i as f64, 0.0, 0.0),
                v: 0.2,
                w: 0.0,
            },
        );
        // A new path every few scans: the old one is superseded while the
        // control thread may still hold it.
        if i.is_multiple_of(3) {
            slots.put_reference(Some(ReferencePath::from_robot_frame(
                &[(2.5, -0.6 + 0.01 * i as f64), (5.0, -0.6)],
                Pose2::default(),
                "corridor",
            )));
        }
    };
    feed(0);
    let (writer, mut reader) = mailbox(StepOutput::default());
    let thread = ControlThread::spawn(
        ControlLoop::new(&platform),
        slots.clone(),
        RealtimeOptions {
            rate_hz: 200.0,
            // As on the robot: scans wake the thread (and deadlines without one).
            wake_on_scan: true,
            on_start: Some(mark_control_thread),
            ..RealtimeOptions::default()
        },
        clock,
        writer,
    )
    .unwrap();
    // Warm-up: the first loads of each slot on the control thread (arc-swap's
    // per-thread debt slots) happen here.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut warm = 0;
    while warm < 20 && Instant::now() < deadline {
        feed(warm);
        std::thread::sleep(Duration::from_millis(5));
        warm += 1;
    }
    COUNTING.store(true, Ordering::SeqCst);
    let stats = thread.stats();
    let start_cycles = stats.cycles.load(Ordering::SeqCst);
    let mut q2 = 0;
    let mut i = 0;
    while stats.cycles.load(Ordering::SeqCst) < start_cycles + 300 && Instant::now() < deadline {
        feed(i);
        i += 1;
        std::thread::sleep(Duration::from_millis(2));
        if let Some(s) = reader.take() {
            q2 += usize::from(s.output.used_reference());
        }
    }
    COUNTING.store(false, Ordering::SeqCst);
    let cycles = stats.cycles.load(Ordering::SeqCst) - start_cycles;
    assert!(thread.stop().is_some());
    assert!(cycles >= 300, "only {cycles} control periods ran in 10 s");
    assert!(q2 > 0, "the reference path was never used");
    assert!(i > 100, "the inputs changed only {i} times");
    assert!(
        stats.scan_steps.load(Ordering::SeqCst) > 0,
        "no step ran on a scan's wake"
    );
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "the control thread allocated"
    );
    assert_eq!(FREES.load(Ordering::SeqCst), 0, "the control thread freed");
    // What the control thread held has been freed by the writers since.
    slots.put_reference(None);
    assert!(
        slots.retired_held() <= 1,
        "{} retired values still held",
        slots.retired_held()
    );
}
