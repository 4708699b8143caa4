//! Marking a 1280 × 720 image: candidates + line of sight + projection +
//! labels + drawing + JPEG encoding (what each VLM query costs before the network).

use convoi_core::camera::{CameraModel, GroundHomography, Intrinsics};
use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::marking::{LabelStyle, MarkingParams, encode_jpeg, mark};
use convoi_core::synthetic::{LidarModel, corridor_with_people, render_corridor, scan};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;

fn marking(c: &mut Criterion) {
    let cam = CameraModel::new(
        Intrinsics {
            width: 1280,
            height: 720,
            fx: 528.0,
            fy: 528.0,
            cx: 640.0,
            cy: 360.0,
        },
        Vector3::new(0.05, 0.0, 0.5),
        0.0,
        10f64.to_radians(),
        0.0,
    );
    let image = render_corridor(&cam, 1.25, &[((2.0, 0.5), 0.25), ((3.5, -0.6), 0.25)]);
    let mut builder = GridBuilder::new(GridOptions::paper(0.25));
    let mut map = builder.new_map();
    builder
        .build(
            &scan(
                &corridor_with_people(),
                Pose2::default(),
                &LidarModel::full_circle(720),
            ),
            &mut map,
        )
        .expect("synthetic scan is valid");
    let h = GroundHomography::from_camera(&cam).expect("valid camera");
    let params = MarkingParams {
        column_spacing: 0.8,
        ..MarkingParams::default()
    };
    let style = LabelStyle::default();
    c.bench_function("mark_draw_jpeg_1280x720", |b| {
        b.iter(|| {
            let marked = mark(black_box(&image), &map, &h, &params, &style);
            encode_jpeg(&marked.image, 85).map(|j| j.len())
        })
    });
}

criterion_group!(benches, marking);
criterion_main!(benches);
