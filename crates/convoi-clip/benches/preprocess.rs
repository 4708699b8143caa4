//! CLIP preprocessing of a 1280 × 720 camera frame (the target: ≤ 3 ms).

use convoi_clip::preprocess;
use criterion::{Criterion, criterion_group, criterion_main};
use image::{Rgb, RgbImage};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let frame = RgbImage::from_fn(1280, 720, |x, y| {
        Rgb([(x % 251) as u8, (y % 241) as u8, ((x + y) % 239) as u8])
    });
    c.bench_function("preprocess_1280x720", |b| {
        b.iter(|| preprocess(black_box(&frame)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
