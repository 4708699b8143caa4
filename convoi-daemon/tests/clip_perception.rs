//! CLIP as the pipeline's perception, on real ONNX Runtime with the tiny
//! generated models (`models/gen_test_models.py`: image embedding = mean
//! colour, text embedding = counts of "red", "green", "blue"), in both
//! layouts; and `convoi demo` naming CLIP as its context detector.

mod common;

use convoi_core::config::{Catalogue, ClipSection, Context};
use convoi_daemon::pipeline::clip_perception::ClipPerception;
use convoi_daemon::pipeline::reference_task::Perception;
use image::{Rgb, RgbImage};
use std::path::PathBuf;

fn catalogue(descriptions: &[(&str, &str)]) -> Catalogue {
    Catalogue {
        context: descriptions
            .iter()
            .map(|(name, description)| Context {
                name: name.to_string(),
                description: description.to_string(),
                behaviour: "drive".into(),
                rows: None,
                check_paved: false,
            })
            .collect(),
        ..Catalogue::default()
    }
}

fn sections(dir: &std::path::Path) -> [(&'static str, ClipSection); 2] {
    let base = ClipSection {
        paved_description: "blue".into(),
        unpaved_description: "red".into(),
        ..ClipSection::default()
    };
    [
        (
            "separate",
            ClipSection {
                vision_model: Some(dir.join("vision.onnx").display().to_string()),
                text_model: Some("text.onnx".into()), // relative to the base dir
                ..base.clone()
            },
        ),
        (
            "combined",
            ClipSection {
                model: Some(dir.join("model.onnx").display().to_string()),
                ..base
            },
        ),
    ]
}

#[test]
fn context_paved_check_and_cached_prompts_in_both_layouts() {
    let Some(dir) = common::clip_test_models() else {
        return;
    };
    let cat = catalogue(&[("warm", "red"), ("grass", "green"), ("sky", "blue")]);
    for (layout, section) in sections(&dir) {
        let mut clip = ClipPerception::load(&section, &dir, &cat)
            .unwrap_or_else(|e| panic!("{layout}: {e}"))
            .expect("a model is configured");
        let green = RgbImage::from_pixel(320, 240, Rgb([20, 200, 30]));
        let c = clip.context(&green).expect("classified");
        assert_eq!(c.name, "grass", "{layout}: {c:?}");
        let names: Vec<_> = c.probabilities.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(names, ["warm", "grass", "sky"]);
        let sum: f64 = c.probabilities.iter().map(|p| p.1).sum();
        assert!((sum - 1.0).abs() < 1e-5, "{layout}: {c:?}");
        assert!(c.probabilities[1].1 > 0.99, "{layout}: {c:?}");

        // Left half blue ("paved"), right half red ("unpaved").
        let img = RgbImage::from_fn(640, 480, |x, _| {
            if x < 320 {
                Rgb([0, 0, 255])
            } else {
                Rgb([255, 0, 0])
            }
        });
        assert_eq!(
            clip.is_paved(&img, (100.0, 240.0), 100),
            Some(true),
            "{layout}"
        );
        assert_eq!(
            clip.is_paved(&img, (540.0, 240.0), 100),
            Some(false),
            "{layout}"
        );

        // The same catalogue again: no new text embeddings; another: once more.
        clip.set_catalogue(&cat).expect("same catalogue");
        assert_eq!(clip.text_embedding_runs(), 1, "{layout}");
        let other = catalogue(&[("warm", "red"), ("sky", "blue")]);
        clip.set_catalogue(&other).expect("new catalogue");
        assert_eq!(clip.text_embedding_runs(), 2, "{layout}");
        assert_eq!(clip.context(&green).map(|c| c.probabilities.len()), Some(2));
    }
}

#[test]
fn no_model_is_none_and_a_missing_file_is_an_error_naming_it() {
    let cat = catalogue(&[("warm", "red")]);
    let none = ClipPerception::load(&ClipSection::default(), std::path::Path::new("."), &cat);
    assert!(matches!(none, Ok(None)));
    let Some(dir) = common::clip_test_models() else {
        return;
    };
    let section = ClipSection {
        model: Some("does-not-exist.onnx".into()),
        ..ClipSection::default()
    };
    let err = ClipPerception::load(&section, &dir, &cat).expect_err("missing file");
    assert!(err.to_string().contains("does-not-exist.onnx"), "{err}");
}

/// Runs `convoi demo --annotator` for 3 sim seconds on the shipped TurtleBot 2
/// file whose `[clip]` names `model`, with `env` set; it must succeed. (stdout, temp dir)
fn demo_with_clip(tag: &str, model: &std::path::Path, env: &[(&str, &str)]) -> (String, PathBuf) {
    let tmp = std::env::temp_dir().join(format!("convoi-demo-clip-{tag}-{}", std::process::id()));
    // The shipped file's [clip] names no model: name the given one.
    let model_line = format!("model = {:?}\n", model.display().to_string());
    common::shipped_turtlebot(&tmp, |text| common::in_section(&text, "clip", &model_line));
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_convoi"));
    cmd.args(["demo", "--annotator", "--timeout", "3", "--config"])
        .arg(tmp.join("robot.toml"))
        .arg("--out")
        .arg(tmp.join("out"));
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run convoi demo");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (stdout, tmp)
}

#[test]
fn demo_uses_clip_when_the_platform_configures_it() {
    let Some(dir) = common::clip_test_models() else {
        return;
    };
    let (stdout, tmp) = demo_with_clip("on", &dir.join("model.onnx"), &[]);
    assert!(
        stdout.contains("context detection: CLIP (") && stdout.contains("model.onnx"),
        "{stdout}"
    );
    // CLIP, not the ground truth, named the context: p over all 5 catalogue contexts.
    let decisions =
        std::fs::read_to_string(tmp.join("out/decisions.jsonl")).expect("decisions.jsonl");
    let first: serde_json::Value =
        serde_json::from_str(decisions.lines().next().expect("a record")).expect("JSON");
    assert_eq!(first["kind"], "context", "{first}");
    let p = first["probabilities"].as_array().expect("probabilities");
    assert_eq!(p.len(), 5, "{first}");
    let sum: f64 = p.iter().filter_map(|e| e[1].as_f64()).sum();
    assert!((sum - 1.0).abs() < 1e-4, "{first}");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn demo_without_onnxruntime_runs_on_ground_truth_and_says_why() {
    let Some(dir) = common::clip_test_models() else {
        return;
    };
    let (stdout, tmp) = demo_with_clip(
        "no-ort",
        &dir.join("model.onnx"),
        &[("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so")],
    );
    assert!(
        stdout.contains("context detection: the scenario's ground truth (a stand-in for CLIP); [clip] cannot be used")
            && stdout.contains("/nonexistent/libonnxruntime.so"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
