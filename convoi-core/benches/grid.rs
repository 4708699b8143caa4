//! O_t from a 720-beam corridor scan with two people: rasterize + distance
//! field + inflation on the 200 × 200 grid.

use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::synthetic::{LidarModel, corridor_with_people, scan};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn grid(c: &mut Criterion) {
    let scan = scan(
        &corridor_with_people(),
        Pose2::default(),
        &LidarModel::full_circle(720),
    );
    let mut builder = GridBuilder::new(GridOptions::paper(0.25));
    let mut map = builder.new_map();
    c.bench_function("grid_inflate_distance_200x200_720beams", |b| {
        b.iter(|| builder.build(black_box(&scan), &mut map).map(|s| s.hits))
    });
}

criterion_group!(benches, grid);
criterion_main!(benches);
