//! Real ONNX Runtime on the tiny CLIP-layout models of
//! `models/gen_test_models.py`, in both layouts. Separate: image embedding =
//! channel means of pixel_values, text embedding = sum of one-hot rows for
//! "red", "green", "blue". Combined (`model.onnx`): the same towers followed by
//! the projections 2·Q and 3·Q (Q the cyclic permutation (a, b, c) → (c, a, b)),
//! which leave every cosine, and so every probability, unchanged.
//! `scripts/test-all` sets ORT_DYLIB_PATH and CONVOI_CLIP_TEST_MODELS; without
//! them these tests say so and pass without running.

use convoi_clip::ClipError;
use convoi_clip::classify::{Classifier, PavedCheck};
use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames, ModelFiles};
use convoi_clip::preprocess;
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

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

fn separate(dir: &Path) -> ModelFiles {
    ModelFiles::Separate {
        vision: dir.join("vision.onnx"),
        text: dir.join("text.onnx"),
    }
}

fn combined(dir: &Path) -> ModelFiles {
    ModelFiles::Combined {
        model: dir.join("model.onnx"),
    }
}

fn options(models: ModelFiles, names: IoNames) -> EncoderOptions {
    EncoderOptions {
        models,
        onnxruntime: None,
        intra_threads: 1,
        names,
    }
}

fn load(models: ModelFiles) -> ClipEncoder {
    ClipEncoder::load(&options(models, IoNames::default())).expect("test models load")
}

/// Both layouts, with a label for assertion messages.
fn layouts(dir: &Path) -> [(&'static str, ClipEncoder); 2] {
    [
        ("separate", load(separate(dir))),
        ("combined", load(combined(dir))),
    ]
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

/// The preprocessed OLIVE channels (see above).
const OLIVE_X: [f32; 3] = [0.704_068, 0.709_177, -0.627_016];

#[test]
fn embeddings_have_the_hand_computed_values() {
    let Some(dir) = models() else { return };
    let mut enc = load(separate(&dir));
    let img = RgbImage::from_pixel(300, 200, Rgb(OLIVE));
    let e = enc
        .embed_image(&preprocess(&img).expect("preprocess"))
        .expect("vision model runs");
    assert_eq!(e.len(), 3);
    for (a, b) in e.iter().zip(OLIVE_X) {
        // ReduceMean over 50 176 float32 values accumulates ~2e-5 of rounding.
        assert!((a - b).abs() < 1e-4, "{e:?}");
    }
    let t = enc
        .embed_texts(&["red and blue".to_string(), "green green".into()])
        .expect("text model runs");
    assert_eq!(t, vec![vec![1.0, 0.0, 1.0], vec![0.0, 2.0, 0.0]]);
}

#[test]
fn combined_model_embeddings_have_the_hand_computed_values() {
    let Some(dir) = models() else { return };
    let mut enc = load(combined(&dir));
    let img = RgbImage::from_pixel(300, 200, Rgb(OLIVE));
    let e = enc
        .embed_image(&preprocess(&img).expect("preprocess"))
        .expect("combined model embeds an image");
    // 2·Q: (x_B, x_R, x_G) doubled.
    let expected = [2.0 * OLIVE_X[2], 2.0 * OLIVE_X[0], 2.0 * OLIVE_X[1]];
    assert_eq!(e.len(), 3);
    for (a, b) in e.iter().zip(expected) {
        assert!((a - b).abs() < 2e-4, "{e:?}");
    }
    // 3·Q: (n_blue, n_red, n_green) tripled; three texts in one batch.
    let t = enc
        .embed_texts(&[
            "red and blue".to_string(),
            "green green".into(),
            "a wall".into(),
        ])
        .expect("combined model embeds texts");
    assert_eq!(
        t,
        vec![
            vec![3.0, 3.0, 0.0],
            vec![0.0, 0.0, 6.0],
            vec![0.0, 0.0, 0.0]
        ]
    );
}

#[test]
fn classification_gives_the_hand_computed_probabilities_in_both_layouts() {
    let Some(dir) = models() else { return };
    let descriptions: Vec<String> = ["red", "green", "blue", "a wall"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let img = RgbImage::from_pixel(640, 480, Rgb(OLIVE));
    let pixels = preprocess(&img).expect("preprocess");
    for (layout, mut enc) in layouts(&dir) {
        let classifier = Classifier::new(&mut enc, &descriptions).expect("prompts embed");
        assert_eq!(classifier.descriptions(), &descriptions[..]);
        let p = classifier.classify(&mut enc, &pixels).expect("classify");
        assert!((p[0] - P_RED).abs() < 1e-4, "{layout}: {p:?}");
        assert!((p[1] - P_GREEN).abs() < 1e-4, "{layout}: {p:?}");
        assert!(p[2] < 1e-26 && p[3] < 1e-26, "{layout}: {p:?}");
    }
}

#[test]
fn paved_check_uses_the_patch_around_the_pixel_in_both_layouts() {
    let Some(dir) = models() else { return };
    for (layout, mut enc) in layouts(&dir) {
        paved_check(layout, &mut enc);
    }
}

fn paved_check(layout: &str, enc: &mut ClipEncoder) {
    let check = PavedCheck::with_descriptions(enc, "red", "green").expect("prompts embed");
    // Left half olive, right half pure red.
    let img = RgbImage::from_fn(640, 480, |x, _| {
        if x < 320 {
            Rgb(OLIVE)
        } else {
            Rgb([255, 0, 0])
        }
    });
    let left = check
        .paved_probability(enc, &img, 100, 240, 200)
        .expect("left patch");
    assert!((left - P_RED).abs() < 1e-4, "{layout}: {left}");
    let right = check
        .paved_probability(enc, &img, 600, 240, 200)
        .expect("right patch");
    assert!(right > 0.999_999, "{layout}: {right}");
}

#[test]
fn missing_model_is_an_error_not_a_panic() {
    let Some(dir) = models() else { return };
    for models in [
        ModelFiles::Separate {
            vision: dir.join("no-such-model.onnx"),
            text: dir.join("text.onnx"),
        },
        ModelFiles::Combined {
            model: dir.join("no-such-model.onnx"),
        },
    ] {
        let err =
            ClipEncoder::load(&options(models, IoNames::default())).expect_err("missing model");
        assert!(matches!(err, ClipError::Model { .. }), "{err}");
        assert!(err.to_string().contains("no-such-model.onnx"), "{err}");
    }
}

/// The error names the model file and the name it lacks.
fn assert_names(err: &ClipError, model: &str, name: &str) {
    let text = err.to_string();
    assert!(matches!(err, ClipError::Model { .. }), "{text}");
    assert!(
        text.contains(model) && text.contains(&format!("{name:?}")),
        "{text}"
    );
}

#[test]
fn a_model_without_the_named_input_is_an_error_naming_model_and_input() {
    let Some(dir) = models() else { return };
    // An override that the model does not have, in each layout and on each side.
    let cases = [
        (
            separate(&dir),
            IoNames {
                pixel_values: Some("image".into()),
                ..IoNames::default()
            },
            "vision.onnx",
            "image",
        ),
        (
            separate(&dir),
            IoNames {
                attention_mask: Some("mask".into()),
                ..IoNames::default()
            },
            "text.onnx",
            "mask",
        ),
        (
            combined(&dir),
            IoNames {
                input_ids: Some("tokens".into()),
                ..IoNames::default()
            },
            "model.onnx",
            "tokens",
        ),
        (
            combined(&dir),
            IoNames {
                image_embeds: Some("image_features".into()),
                ..IoNames::default()
            },
            "model.onnx",
            "image_features",
        ),
    ];
    for (models, names, model, name) in cases {
        let err = ClipEncoder::load(&options(models, names)).expect_err("unknown name");
        assert_names(&err, model, name);
    }
    // A "combined" model without the standard inputs (the text model): no guessing.
    let err = ClipEncoder::load(&options(
        ModelFiles::Combined {
            model: dir.join("text.onnx"),
        },
        IoNames::default(),
    ))
    .expect_err("text model is not a combined model");
    assert_names(&err, "text.onnx", "pixel_values");
}

#[test]
fn overridden_names_that_exist_are_used() {
    let Some(dir) = models() else { return };
    let names = IoNames {
        pixel_values: Some("pixel_values".into()),
        image_embeds: Some("image_embeds".into()),
        input_ids: Some("input_ids".into()),
        text_embeds: Some("text_embeds".into()),
        attention_mask: Some("attention_mask".into()),
    };
    let mut enc = ClipEncoder::load(&options(combined(&dir), names)).expect("loads");
    let t = enc.embed_texts(&["blue".to_string()]).expect("embeds");
    assert_eq!(t, vec![vec![3.0, 0.0, 0.0]]);
}
