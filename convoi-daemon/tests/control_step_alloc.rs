//! The control step allocates nothing after warm-up, with a reference path in
//! the slots and new scans arriving (its own test binary: the counting
//! allocator is process-wide and this file holds one test).

use convoi_core::config::parse_platform;
use convoi_core::frames::Pose2;
use convoi_core::reference::ReferencePath;
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use convoi_daemon::pipeline::control::ControlLoop;
use convoi_daemon::pipeline::slots::{InputSlots, Odometry};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static COUNTING: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn control_step_allocates_nothing_after_warm_up() {
    let platform = parse_platform(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/turtlebot2.toml"
        ))
        .unwrap(),
    )
    .unwrap();
    let slots = InputSlots::default();
    let scans: Vec<_> = (0..4)
        .map(|i| {
            let s = scan(
                &corridor_with_people(),
                Pose2::new(0.05 * i as f64, 0.0, 0.0),
                &LidarModel::full_circle(720),
            );
            Arc::new(convoi_daemon::pipeline::slots::Stamped {
                stamp: 0.0,
                value: s,
            })
        })
        .collect();
    slots.put_goal(0.0, (8.0, 0.0));
    slots.put_reference(Some(ReferencePath::from_robot_frame(
        &[(2.5, -0.6), (5.0, -0.6)],
        Pose2::default(),
        "corridor",
    )));
    let mut control = ControlLoop::new(&platform);
    // The I/O side's stores allocate (new Arcs); they happen outside the counted region,
    // as they do on another thread on the robot.
    let mut step = |i: usize, count: bool| {
        let t = 0.1 * i as f64;
        let mut s = (*scans[i % scans.len()]).clone();
        s.stamp = t;
        slots.scan.store(Some(Arc::new(s)));
        slots.put_odom(
            t,
            Odometry {
                pose: Pose2::new(0.01 * i as f64, 0.0, 0.0),
                v: 0.2,
                w: 0.0,
            },
        );
        COUNTING.store(count, Ordering::SeqCst);
        let out = control.step(t, &slots);
        COUNTING.store(false, Ordering::SeqCst);
        out
    };
    for i in 0..3 {
        step(i, false);
    }
    let mut q2 = 0;
    for i in 3..100 {
        q2 += usize::from(step(i, true).used_reference());
    }
    assert!(q2 > 0, "the reference path was never used");
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "control steps allocated"
    );
}
