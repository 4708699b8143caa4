//! `convoi clip tokenize | preprocess | classify` end to end.

mod common;

use std::path::Path;
use std::process::Command;

fn convoi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_convoi"))
}

use common::{clip_test_models, repo, test_env_path};

#[test]
fn tokenize_prints_the_ids_as_json() {
    let out = convoi()
        .args(["clip", "tokenize", "This is a picture of a corridor"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "[49406,589,533,320,1674,539,320,20592,49407]"
    );
}

#[test]
fn preprocess_writes_an_npy_tensor() {
    let dir = std::env::temp_dir().join(format!("convoi-clip-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let npy = dir.join("kafka.npy");
    let image = repo().join("crates/convoi-clip/tests/fixtures/franz-kafka.jpg");
    let out = convoi()
        .arg("clip")
        .arg("preprocess")
        .arg(&image)
        .arg("--npy")
        .arg(&npy)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&npy).expect("npy written");
    let (shape, data) = convoi_clip::npy::decode_f32(&bytes).expect("valid npy");
    assert_eq!(shape, vec![1, 3, 224, 224]);
    assert_eq!(data.len(), 3 * 224 * 224);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `convoi clip classify --json` of the Kafka picture with `config` and
/// `extra` arguments: p per context, and stderr.
fn classify_json(
    config: &Path,
    extra: &[&std::ffi::OsStr],
) -> (serde_json::Map<String, serde_json::Value>, String) {
    let out = convoi()
        .args(["clip", "classify", "--json", "--config"])
        .arg(config)
        .arg(repo().join("crates/convoi-clip/tests/fixtures/franz-kafka.jpg"))
        .args(extra)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    (v.as_object().cloned().expect("object"), stderr)
}

#[test]
fn classify_prints_one_probability_per_context() {
    let Some(models) = clip_test_models() else {
        return;
    };
    let (vision, text) = (models.join("vision.onnx"), models.join("text.onnx"));
    let (map, _) = classify_json(
        &repo().join("config/turtlebot2.toml"),
        &[
            "--vision-model".as_ref(),
            vision.as_os_str(),
            "--text-model".as_ref(),
            text.as_os_str(),
        ],
    );
    assert_eq!(map.len(), 5);
    // The tiny text model knows only "red", "green", "blue": every context prompt embeds to zero → uniform.
    for p in map.values() {
        assert!((p.as_f64().expect("number") - 0.2).abs() < 1e-6, "{map:?}");
    }
}

#[test]
fn classify_with_the_combined_model() {
    let Some(models) = clip_test_models() else {
        return;
    };
    let model = models.join("model.onnx");
    let (map, _) = classify_json(
        &repo().join("config/turtlebot2.toml"),
        &["--model".as_ref(), model.as_os_str()],
    );
    assert_eq!(map.len(), 5, "{map:?}");
}

#[test]
fn classify_without_onnxruntime_is_a_clear_error() {
    let out = convoi()
        .env("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so")
        .args(["clip", "classify", "--config"])
        .arg(repo().join("config/turtlebot2.toml"))
        .arg(repo().join("crates/convoi-clip/tests/fixtures/franz-kafka.jpg"))
        .args([
            "--vision-model",
            "/nonexistent/v.onnx",
            "--text-model",
            "/nonexistent/t.onnx",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("does not exist") || err.contains("v.onnx"),
        "{err}"
    );
}

/// The shipped TurtleBot 2 file in a temp dir, its `[clip]` naming
/// `clip_lines` (relative paths are then relative to the temp dir).
fn platform_with_clip(name: &str, clip_lines: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-clip-cli-{name}-{}", std::process::id()));
    common::shipped_turtlebot(&dir, |text| common::in_section(&text, "clip", clip_lines))
}

/// `[clip]` lines naming the separate tiny models in `models`.
fn separate_layout(models: &Path) -> String {
    format!(
        "vision_model = {:?}\ntext_model = {:?}\n",
        models.join("vision.onnx").display().to_string(),
        models.join("text.onnx").display().to_string()
    )
}

#[test]
fn classify_uses_the_models_of_the_platform_files_clip_section() {
    let Some(models) = clip_test_models() else {
        return;
    };
    let config = platform_with_clip("section", &separate_layout(&models));
    let (map, _) = classify_json(&config, &[]);
    let sum: f64 = map.values().filter_map(|p| p.as_f64()).sum();
    assert_eq!(map.len(), 5, "{map:?}");
    assert!((sum - 1.0).abs() < 1e-4, "{map:?}");
    let _ = std::fs::remove_dir_all(config.parent().expect("dir"));
}

#[test]
fn classify_on_openvino_agrees_with_the_cpu_provider() {
    let (Some(models), Some(openvino)) = (clip_test_models(), test_env_path("CONVOI_ORT_OPENVINO"))
    else {
        return;
    };
    let layout = separate_layout(&models);
    let cpu = platform_with_clip("cpu", &layout);
    let dir = std::env::temp_dir().join(format!("convoi-clip-cli-openvino-{}", std::process::id()));
    let ov = common::shipped_turtlebot(&dir, |text| {
        let shipped = "execution_provider = \"cpu\"";
        assert!(text.contains(shipped), "the shipped file sets {shipped}");
        common::in_section(
            &text.replace(shipped, "execution_provider = \"openvino\""),
            "clip",
            &format!(
                "{layout}onnxruntime = {:?}\n",
                openvino.display().to_string()
            ),
        )
    });
    let (p_cpu, err_cpu) = classify_json(&cpu, &[]);
    let (p_ov, err_ov) = classify_json(&ov, &[]);
    assert!(
        err_cpu.contains("CLIP on ONNX Runtime CPU (f32)"),
        "{err_cpu}"
    );
    assert!(
        err_ov.contains("CLIP on OpenVINO CPU (f32)")
            && err_ov.contains(&openvino.display().to_string()),
        "{err_ov}"
    );
    assert_eq!(p_cpu.len(), 5);
    assert_eq!(
        p_cpu.keys().collect::<Vec<_>>(),
        p_ov.keys().collect::<Vec<_>>()
    );
    for (name, p) in &p_cpu {
        let (a, b) = (
            p.as_f64().unwrap_or(f64::NAN),
            p_ov[name].as_f64().unwrap_or(f64::NAN),
        );
        assert!((a - b).abs() < 1e-3, "{name}: CPU {a} vs OpenVINO {b}");
    }
    for c in [cpu, ov] {
        let _ = std::fs::remove_dir_all(c.parent().expect("dir"));
    }
}

#[test]
fn classify_without_any_model_says_where_to_name_one() {
    let out = convoi()
        .args(["clip", "classify", "--config"])
        .arg(repo().join("config/turtlebot2.toml"))
        .arg(repo().join("crates/convoi-clip/tests/fixtures/franz-kafka.jpg"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--model") && err.contains("[clip]"), "{err}");
}
