//! One DWA planning step, 20 v × 40 ω samples × 30 steps, on the corridor
//! grid with two people (720 beams), with and without a reference path
//! (Q2 / Q1): the planner (`fast`) beside the pre-#25 one it must agree with
//! (`reference`, `planner::reference_dwa`), in one group per case so that one
//! run measures both on the same machine and inputs (docs/planner.md).

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::planner::reference_dwa::ReferencePlanner;
use convoi_core::planner::{PlanInput, Planner, PlannerParams};
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn planner(c: &mut Criterion) {
    let scan = scan(
        &corridor_with_people(),
        Pose2::default(),
        &LidarModel::full_circle(720),
    );
    let mut builder = GridBuilder::new(GridOptions::paper(0.25));
    let mut map = builder.new_map();
    builder
        .build(&scan, &mut map)
        .expect("synthetic scan is valid");
    let params = PlannerParams::default();
    assert_eq!(
        (
            params.linear_samples,
            params.angular_samples,
            params.steps()
        ),
        (20, 40, 30)
    );
    let mut planner = Planner::new(params);
    let mut reference_planner = ReferencePlanner::new(params);
    let reference = [(2.5, -0.6), (5.0, -0.6)];
    // At 0.2 m/s the window lies above the obstacle term's floor speed
    // (v_max / 2); from rest it does not, and each ω's arc at the floor speed
    // is scanned as well.
    for (name, reference, v) in [
        ("q1", &[][..], 0.2),
        ("q2_reference", &reference[..], 0.2),
        ("q1_from_rest", &[][..], 0.0),
    ] {
        let input = PlanInput {
            map: &map,
            velocity: (v, 0.0),
            goal: (8.0, 0.0),
            reference,
        };
        assert_eq!(planner.plan(&input), reference_planner.plan(&input));
        let mut group = c.benchmark_group(format!("dwa_step_20x40x30_{name}"));
        group.bench_function("reference", |b| {
            b.iter(|| reference_planner.plan(black_box(&input)))
        });
        group.bench_function("fast", |b| b.iter(|| planner.plan(black_box(&input))));
        group.finish();
    }
}

criterion_group!(benches, planner);
criterion_main!(benches);
