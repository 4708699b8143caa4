//! One DWA planning step, 20 v × 40 ω samples × 30 steps, on the corridor
//! grid with two people (720 beams), with and without a reference path
//! (Q2 / Q1): the planner (`fast`) beside the pre-#25 one it must agree with
//! (`reference`, `planner::reference_dwa`), in one group per case so that one
//! run measures both on the same machine and inputs (docs/planner.md).
//! `dwa_recorded_64_steps` plans 64 recorded planning steps spread evenly
//! over `tests/data/plan_inputs.bin` (from `convoi eval` runs of all
//! scenarios, with the shipped platforms' clearance caps), one after the
//! other, with each planner.

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::planner::plan_record::PlanRecords;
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

/// Planning steps recorded from `convoi eval` runs, each on its map.
const RECORDED_STEPS: usize = 64;

fn recorded(c: &mut Criterion) {
    let set = PlanRecords::decode(include_bytes!("../tests/data/plan_inputs.bin"))
        .expect("tests/data/plan_inputs.bin decodes");
    let mut builders: Vec<_> = set.setups.iter().map(|s| s.grid_builder()).collect();
    let mut points = Vec::new();
    let every = (set.records.len() / RECORDED_STEPS).max(1);
    let records: Vec<_> = set
        .records
        .iter()
        .step_by(every)
        .take(RECORDED_STEPS)
        .collect();
    let maps: Vec<_> = records
        .iter()
        .map(|r| {
            let mut map = builders[r.setup].new_map();
            r.rebuild_map(&mut builders[r.setup], &mut points, &mut map);
            map
        })
        .collect();
    let mut fast: Vec<Planner> = set.setups.iter().map(|s| Planner::new(s.params)).collect();
    let mut reference: Vec<ReferencePlanner> = set
        .setups
        .iter()
        .map(|s| ReferencePlanner::new(s.params))
        .collect();
    for (&r, map) in records.iter().zip(&maps) {
        fast[r.setup].set_speed_cap(r.speed_cap);
        reference[r.setup].set_speed_cap(r.speed_cap);
        let input = r.input(map);
        assert_eq!(fast[r.setup].plan(&input), reference[r.setup].plan(&input));
    }
    let mut group = c.benchmark_group(format!("dwa_recorded_{RECORDED_STEPS}_steps"));
    group.bench_function("reference", |b| {
        b.iter(|| {
            for (&r, map) in records.iter().zip(&maps) {
                let p = &mut reference[r.setup];
                p.set_speed_cap(r.speed_cap);
                black_box(p.plan(black_box(&r.input(map))));
            }
        })
    });
    group.bench_function("fast", |b| {
        b.iter(|| {
            for (&r, map) in records.iter().zip(&maps) {
                let p = &mut fast[r.setup];
                p.set_speed_cap(r.speed_cap);
                black_box(p.plan(black_box(&r.input(map))));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, planner, recorded);
criterion_main!(benches);
