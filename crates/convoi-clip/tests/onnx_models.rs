//! Real ONNX Runtime on the tiny CLIP-layout models of
//! `models/gen_test_models.py` (image embedding = channel means of
//! pixel_values; text embedding = sum of one-hot rows for "red", "green",
//! "blue"). `scripts/test-all` sets ORT_DYLIB_PATH and CONVOI_CLIP_TEST_MODELS;
//! without them these tests say so and pass without running.

use convoi_clip::ClipError;
use convoi_clip::classify::{Classifier, PavedCheck};
use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames};
use convoi_clip::preprocess;
use image::{Rgb, RgbImage};
use std::path::PathBuf;

fn models() -> Option<PathBuf> {
    match std::env::var_os("CONVOI_CLIP_TEST_MODELS") {
        Some(dir) => Some(PathBuf::from(dir)),
        None => {
            eprintln!(
                "CONVOI_CLIP_TEST_MODELS is not set (scripts/test-all sets it): ONNX Runtime tests not run"
            );
            None
        }
    }
}

fn encoder(dir: &std::path::Path) -> ClipEncoder {
    let options = EncoderOptions {
        vision_model: dir.join("vision.onnx"),
        text_model: dir.join("text.onnx"),
        onnxruntime: None,
        intra_threads: 1,
        names: IoNames::default(),
    };
    ClipEncoder::load(&options).expect("test models load")
}

/// Hand computation for the colour (171, 164, 60): the preprocessed channels are
/// x = ((171/255 − 0.48145466)/0.26862954, (164/255 − 0.4578275)/0.26130258, (60/255 − 0.40821073)/0.27577711)
///   = (0.704068, 0.709177, −0.627016), |x| = 1.179746,
/// so cos(x, red) = 0.596798, cos(x, green) = 0.601128, cos(x, blue) = −0.531485, and 0 for a
/// description without a colour word. p = softmax(100 · cos):
/// p_green / p_red = e^0.433017 = 1.541907 → p_red = 0.393406, p_green = 0.606594, the rest < 1e-26.
const OLIVE: [u8; 3] = [171, 164, 60];
const P_RED: f32 = 0.393_406;
const P_GREEN: f32 = 0.606_594;

#[test]
fn embeddings_have_the_hand_computed_values() {
    let Some(dir) = models() else { return };
    let mut enc = encoder(&dir);
    let img = RgbImage::from_pixel(300, 200, Rgb(OLIVE));
    let e = enc
        .embed_image(&preprocess(&img).expect("preprocess"))
        .expect("vision model runs");
    let expected = [0.704_068f32, 0.709_177, -0.627_016];
    for (a, b) in e.iter().zip(expected) {
        // ReduceMean over 50 176 float32 values accumulates ~2e-5 of rounding.
        assert!((a - b).abs() < 1e-4, "{e:?}");
    }
    let t = enc
        .embed_texts(&["red and blue".to_string(), "green green".into()])
        .expect("text model runs");
    assert_eq!(t, vec![vec![1.0, 0.0, 1.0], vec![0.0, 2.0, 0.0]]);
}

#[test]
fn classification_gives_the_hand_computed_probabilities() {
    let Some(dir) = models() else { return };
    let mut enc = encoder(&dir);
    let descriptions: Vec<String> = ["red", "green", "blue", "a wall"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let classifier = Classifier::new(&mut enc, &descriptions).expect("prompts embed");
    let img = RgbImage::from_pixel(640, 480, Rgb(OLIVE));
    let p = classifier
        .classify(&mut enc, &preprocess(&img).expect("preprocess"))
        .expect("classify");
    assert!((p[0] - P_RED).abs() < 1e-4, "{p:?}");
    assert!((p[1] - P_GREEN).abs() < 1e-4, "{p:?}");
    assert!(p[2] < 1e-26 && p[3] < 1e-26, "{p:?}");
}

#[test]
fn paved_check_uses_the_patch_around_the_pixel() {
    let Some(dir) = models() else { return };
    let mut enc = encoder(&dir);
    let check = PavedCheck::with_descriptions(&mut enc, "red", "green").expect("prompts embed");
    // Left half olive, right half pure red.
    let img = RgbImage::from_fn(640, 480, |x, _| {
        if x < 320 {
            Rgb(OLIVE)
        } else {
            Rgb([255, 0, 0])
        }
    });
    let left = check
        .paved_probability(&mut enc, &img, 100, 240, 200)
        .expect("left patch");
    assert!((left - P_RED).abs() < 1e-4, "{left}");
    let right = check
        .paved_probability(&mut enc, &img, 600, 240, 200)
        .expect("right patch");
    assert!(right > 0.999_999, "{right}");
}

#[test]
fn missing_model_is_an_error_not_a_panic() {
    let Some(dir) = models() else { return };
    let options = EncoderOptions {
        vision_model: dir.join("no-such-model.onnx"),
        text_model: dir.join("text.onnx"),
        onnxruntime: None,
        intra_threads: 1,
        names: IoNames::default(),
    };
    let err = ClipEncoder::load(&options).expect_err("missing model");
    assert!(matches!(err, ClipError::Model { .. }), "{err}");
}
