//! Camera render time: 640 × 480 (the target: ≤ 20 ms) with the
//! TurtleBot 2 camera's mount and horizontal field of view, and the
//! platform's own 1280 × 720, in a scene with walls, people and a ceiling
//! (people_group) and an outdoor one with painted lines (crosswalk).

use convoi_core::camera::{CameraModel, Intrinsics};
use convoi_core::config::parse_platform;
use convoi_sim::{SimOptions, World, builtin};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn world(name: &str) -> Option<(World, CameraModel)> {
    let platform = parse_platform(include_str!("../../../config/turtlebot2.toml")).ok()?;
    let scenario = builtin(name)?.ok()?;
    let world = World::new(scenario, &platform, SimOptions::default());
    let mut cam = platform.camera.model();
    // 640 × 480 with the same horizontal field of view.
    let k = cam.intrinsics;
    let f = k.fx * 640.0 / k.width as f64;
    cam.intrinsics = Intrinsics {
        width: 640,
        height: 480,
        fx: f,
        fy: f,
        cx: 320.0,
        cy: 240.0,
    };
    Some((world, cam))
}

fn render(c: &mut Criterion) {
    for name in ["people_group", "crosswalk"] {
        let Some((world, cam)) = world(name) else {
            eprintln!("cannot set up {name}");
            return;
        };
        c.bench_function(&format!("render_640x480_{name}"), |b| {
            b.iter(|| black_box(world.render_with(black_box(&cam))))
        });
    }
    if let Some((world, _)) = world("people_group") {
        c.bench_function("render_1280x720_people_group", |b| {
            b.iter(|| black_box(world.render()))
        });
    }
}

criterion_group!(benches, render);
criterion_main!(benches);
