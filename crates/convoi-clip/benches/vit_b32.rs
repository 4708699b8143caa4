//! Image encoding with a ViT-B/32-shaped CLIP vision model (random weights,
//! `models/gen_vit_b32.py`) on ONNX Runtime with 1 intra-op thread — the
//! issue's target is ≤ 90 ms median — and, when it was generated too, its
//! dynamic-int8 version (`…-int8.onnx` beside it), for comparison.
//!
//! Needs the generated model and libonnxruntime; without them it says how to
//! get them and exits without measuring:
//!
//! ```sh
//! CONVOI_BENCH_MODELS=1 source scripts/clip-test-env.sh
//! cargo bench -p convoi-clip --bench vit_b32
//! ```

use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames, ModelFiles};
use convoi_clip::preprocess;
use criterion::Criterion;
use image::{Rgb, RgbImage};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

const HOW: &str = "generate it and set up ONNX Runtime with:\n  CONVOI_BENCH_MODELS=1 source scripts/clip-test-env.sh\nthen run again: cargo bench -p convoi-clip --bench vit_b32";

fn workspace_target(rest: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target")).join(rest)
}

/// The fp32 model and its int8 version (which may be missing).
fn model_paths() -> (PathBuf, PathBuf) {
    let vision = std::env::var_os("CONVOI_CLIP_BENCH_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_target("clip-bench-models/vit-b32-vision.onnx"));
    let int8 = vision.with_file_name(format!(
        "{}-int8.onnx",
        vision
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    ));
    (vision, int8)
}

/// The encoder for `vision`, or why not (printed, and the bench exits 0 without measuring).
fn setup(vision: PathBuf) -> Result<ClipEncoder, String> {
    // The tiny text model of the tests: the encoder wants one, the benchmark never runs it.
    let text = std::env::var_os("CONVOI_CLIP_TEST_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_target("clip-test-models"))
        .join("text.onnx");
    for (what, path) in [("ViT-B/32 model", &vision), ("test text model", &text)] {
        if !path.is_file() {
            return Err(format!("no {what} at {}; {HOW}", path.display()));
        }
    }
    convoi_clip::runtime::find_library(None).map_err(|e| format!("{e}; {HOW}"))?;
    ClipEncoder::load(&EncoderOptions {
        models: ModelFiles::Separate { vision, text },
        onnxruntime: None,
        intra_threads: 1,
        names: IoNames::default(),
    })
    .map_err(|e| format!("{e}; {HOW}"))
}

fn main() {
    let (fp32, int8) = model_paths();
    let mut encoder = match setup(fp32) {
        Ok(e) => e,
        Err(why) => {
            eprintln!("vit_b32 benchmark not run: {why}");
            return;
        }
    };
    let frame = RgbImage::from_fn(1280, 720, |x, y| {
        Rgb([(x % 251) as u8, (y % 241) as u8, ((x + y) % 239) as u8])
    });
    let pixels = match preprocess(&frame) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("vit_b32 benchmark not run: preprocessing failed: {e}");
            return;
        }
    };
    match encoder.embed_image(&pixels) {
        Ok(e) if e.len() == 512 && e.iter().all(|v| v.is_finite()) => {}
        other => {
            eprintln!("vit_b32 benchmark not run: unexpected embedding {other:?}");
            return;
        }
    }
    let mut c = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(8))
        .configure_from_args();
    c.bench_function("vit_b32_image_encode_1_thread", |b| {
        b.iter(|| encoder.embed_image(black_box(&pixels)))
    });
    drop(encoder);
    if int8.is_file() {
        match setup(int8) {
            Ok(mut encoder) => {
                c.bench_function("vit_b32_int8_image_encode_1_thread", |b| {
                    b.iter(|| encoder.embed_image(black_box(&pixels)))
                });
            }
            Err(why) => eprintln!("int8 variant not run: {why}"),
        }
    }
    c.final_summary();
}
