//! After warm-up, building O_t from a scan and planning a step allocate nothing.
//! (Its own test binary: the counting allocator is process-wide, and this file
//! holds a single test so no other test allocates meanwhile.)

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::planner::{PlanInput, Planner, PlannerParams};
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn grid_and_planning_steps_allocate_nothing_after_warm_up() {
    let scans: Vec<_> = (0..5)
        .map(|i| {
            scan(
                &corridor_with_people(),
                Pose2::new(0.1 * i as f64, 0.05 * i as f64, 0.02 * i as f64),
                &LidarModel::full_circle(720),
            )
        })
        .collect();
    let mut builder = GridBuilder::new(GridOptions {
        n: 200,
        resolution: 0.05,
        inflation_radius: 0.25,
        lidar_extrinsic: Pose2::new(0.1, 0.0, 0.0),
        too_close_is_obstacle: false,
        min_range_max: 0.0,
    });
    let mut map = builder.new_map();
    let mut planner = Planner::new(PlannerParams::default());
    let reference = [(2.5, -0.6), (5.0, -0.6)];
    let mut trajectory = Vec::with_capacity(64);
    let mut step = |i: usize| {
        builder
            .build(&scans[i % scans.len()], &mut map)
            .expect("valid scan");
        let report = planner.plan(&PlanInput {
            map: &map,
            velocity: (0.2, 0.05 * (i % 3) as f64),
            goal: (8.0, 0.5),
            reference: if i.is_multiple_of(2) { &reference } else { &[] },
        });
        planner.best_trajectory(&mut trajectory);
        report.admissible
    };
    // Warm-up: the first scan fills the beam table.
    step(0);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut admissible = 0;
    for i in 1..200 {
        admissible += step(i);
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(admissible > 0);
    assert!(!trajectory.is_empty());
    assert_eq!(
        after - before,
        0,
        "{} allocations in 199 grid + plan steps",
        after - before
    );
}
