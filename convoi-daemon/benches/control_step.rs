//! The whole control step, `ControlLoop::step` (slots → grid and distance
//! field → DWA → limits), with the shipped turtlebot2 platform, on the
//! corridor with two people (720 beams) at 0.2 m/s toward a goal 8 m ahead:
//! `new_scan` puts a new scan before each step (outside the measurement), so
//! the grid is rebuilt as on the robot every period; `same_scan` steps again
//! on one scan (the planner and limits only). Compare with
//! `cargo bench -p convoi-core --bench planner` (the DWA step alone).

use convoi_core::config::parse_platform;
use convoi_core::frames::Pose2;
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use convoi_core::time::Stamp;
use convoi_daemon::pipeline::control::{ControlLoop, ControlOutput, ControlStatus};
use convoi_daemon::pipeline::slots::{InputSlots, Odometry};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// Panics unless `out` planned: a step that returned early measures nothing.
fn assert_planned(out: &ControlOutput, which: &str) {
    assert!(
        matches!(out.status, ControlStatus::Planned(_)),
        "{which} does not plan: {:?}",
        out.status
    );
}

fn control_step(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/turtlebot2.toml"
    ))
    .expect("read config/turtlebot2.toml");
    let platform = parse_platform(&text).expect("the shipped platform parses");
    let room = corridor_with_people();
    let scans: Vec<_> = (0..4)
        .map(|i| {
            scan(
                &room,
                Pose2::new(0.02 * i as f64, 0.0, 0.0),
                &LidarModel::full_circle(720),
            )
        })
        .collect();
    let slots = InputSlots::default();
    let mut control = ControlLoop::new(&platform);
    let mut t = Stamp::from_secs_f64(1.0);
    let odom = Odometry {
        pose: Pose2::default(),
        v: 0.2,
        w: 0.0,
    };
    slots.put_goal(t, (8.0, 0.0));
    let mut i = 0usize;
    let mut put = |t: Stamp| {
        slots.put_scan(t, scans[i % scans.len()].clone());
        slots.put_odom(t, odom);
        i += 1;
    };
    put(t);
    let first = control.step(Stamp(t.0 + 1_000_000), &slots);
    assert_planned(&first, "the first step");
    let mut group = c.benchmark_group("control_step_turtlebot2_720_beams");
    group.bench_function("new_scan", |b| {
        b.iter_batched(
            || {
                t = Stamp(t.0 + 100_000_000);
                put(t);
                Stamp(t.0 + 1_000_000)
            },
            |now| black_box(control.step(now, &slots)),
            // One input per batch: the slots hold only the newest scan.
            BatchSize::PerIteration,
        )
    });
    // What the last measured step did: planned (not an early return).
    t = Stamp(t.0 + 100_000_000);
    put(t);
    let last = control.step(Stamp(t.0 + 1_000_000), &slots);
    assert_planned(&last, "the step after a new scan");
    let now = Stamp(t.0 + 2_000_000);
    group.bench_function("same_scan", |b| {
        b.iter(|| black_box(control.step(black_box(now), &slots)))
    });
    group.finish();
}

criterion_group!(benches, control_step);
criterion_main!(benches);
