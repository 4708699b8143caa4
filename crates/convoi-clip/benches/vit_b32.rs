//! Image encoding with a ViT-B/32-shaped CLIP vision model (random weights,
//! `models/gen_vit_b32.py`) on ONNX Runtime with 1 intra-op thread — the
//! issue's target is ≤ 90 ms median — on ONNX Runtime's CPU provider, on
//! the OpenVINO execution provider in f32 and bf16 (when the loaded ONNX
//! Runtime has it: `CONVOI_ORT_OPENVINO`, which the set-up script exports, is
//! preferred), and, when it was generated too, its dynamic-int8 version
//! (`…-int8.onnx` beside it) on the CPU provider. Each variant prints the
//! cosine of its embedding to the CPU provider's f32 one first.
//!
//! Needs the generated model and libonnxruntime; without them it says how to
//! get them and exits without measuring:
//!
//! ```sh
//! CONVOI_BENCH_MODELS=1 source scripts/clip-test-env.sh
//! cargo bench -p convoi-clip --bench vit_b32
//! ```

use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames, ModelFiles};
use convoi_clip::{Backend, Precision, preprocess};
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

/// The ONNX Runtime to load: the OpenVINO build when the test set-up made one
/// (`CONVOI_ORT_OPENVINO`; it has the CPU provider too), else the usual search.
fn library() -> Option<PathBuf> {
    std::env::var_os("CONVOI_ORT_OPENVINO")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// The encoder for `vision` on `backend`, or why not (printed, and the bench exits 0 without measuring).
fn setup(vision: PathBuf, backend: Backend) -> Result<ClipEncoder, String> {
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
    let onnxruntime = library();
    convoi_clip::runtime::find_library(onnxruntime.as_deref())
        .map_err(|e| format!("{e}; {HOW}"))?;
    ClipEncoder::load(&EncoderOptions {
        models: ModelFiles::Separate { vision, text },
        onnxruntime,
        intra_threads: 1,
        backend,
        names: IoNames::default(),
    })
    .map_err(|e| format!("{e}; {HOW}"))
}

/// Cosine of two embeddings.
fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let norm = |v: &[f32]| v.iter().map(|x| x * x).sum::<f32>().sqrt();
    dot / (norm(a) * norm(b))
}

fn main() {
    let (fp32, int8) = model_paths();
    let mut encoder = match setup(fp32.clone(), Backend::Cpu) {
        Ok(e) => e,
        Err(why) => {
            eprintln!("vit_b32 benchmark not run: {why}");
            return;
        }
    };
    if let Some(lib) = convoi_clip::runtime::loaded_library() {
        eprintln!("ONNX Runtime: {}", lib.display());
    }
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
    let reference = match encoder.embed_image(&pixels) {
        Ok(e) if e.len() == 512 && e.iter().all(|v| v.is_finite()) => e,
        other => {
            eprintln!("vit_b32 benchmark not run: unexpected embedding {other:?}");
            return;
        }
    };
    let mut c = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(8))
        .configure_from_args();
    c.bench_function("vit_b32_image_encode_1_thread", |b| {
        b.iter(|| encoder.embed_image(black_box(&pixels)))
    });
    drop(encoder);
    let mut variants = vec![];
    match convoi_clip::backend::openvino_available() {
        Ok(true) => {
            variants.push((
                "vit_b32_openvino_f32_image_encode_1_thread",
                fp32.clone(),
                Backend::OpenVino(Precision::F32),
            ));
            variants.push((
                "vit_b32_openvino_bf16_image_encode_1_thread",
                fp32,
                Backend::OpenVino(Precision::Bf16),
            ));
        }
        _ => eprintln!(
            "OpenVINO variants not run: the loaded ONNX Runtime has no OpenVINO execution provider (CONVOI_ORT_OPENVINO names one; scripts/clip-test-env.sh installs it)"
        ),
    }
    if int8.is_file() {
        variants.push(("vit_b32_int8_image_encode_1_thread", int8, Backend::Cpu));
    }
    for (id, model, backend) in variants {
        let mut encoder = match setup(model, backend) {
            Ok(e) => e,
            Err(why) => {
                eprintln!("{id} not run: {why}");
                continue;
            }
        };
        match encoder.embed_image(&pixels) {
            Ok(e) => eprintln!(
                "{id}: cosine to the CPU provider's f32 embedding {:.6}",
                cosine(&e, &reference)
            ),
            Err(e) => {
                eprintln!("{id} not run: {e}");
                continue;
            }
        }
        c.bench_function(id, |b| b.iter(|| encoder.embed_image(black_box(&pixels))));
    }
    c.final_summary();
}
