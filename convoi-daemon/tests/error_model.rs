//! `convoi eval --vlm-model PROFILE`: the VLM error model (a stand-in for a
//! VLM's mistakes, calibrated to the paper's Table I) changes Table I, and
//! says it is a stand-in.

use std::path::Path;
use std::process::Command;

/// Runs an eval of corridor_right with the no-MMVM method over `seeds` seeds
/// and returns its stdout and the rows of eval.json.
fn eval(out: &Path, vlm_model: &str, seeds: &str) -> (String, Vec<serde_json::Value>) {
    let _ = std::fs::remove_dir_all(out);
    let r = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args([
            "eval",
            "--scenarios",
            "corridor_right",
            "--methods",
            "no-mmvm",
            "--seeds",
            seeds,
            "--no-record",
            "--vlm-model",
            vlm_model,
            "--out",
        ])
        .arg(out)
        .output()
        .expect("run convoi");
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert!(
        r.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let json = std::fs::read_to_string(out.join("eval.json")).expect("eval.json");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&json).expect("eval.json is JSON");
    (stdout, rows)
}

#[test]
fn the_error_model_changes_table_i_and_is_named_a_stand_in() {
    let base = std::env::temp_dir().join(format!("convoi-error-model-{}", std::process::id()));
    let (plain_out, plain) = eval(&base.join("none"), "none", "1");
    // Two seeds: the corridor needs one query or two, and each picks an
    // unacceptable marker with probability 0.913.
    let (model_out, model) = eval(&base.join("no-mmvm"), "no-mmvm", "2");
    assert!(plain_out.contains("ground-truth annotator"), "{plain_out}");
    assert!(
        model_out.contains(
            "error model no-mmvm (a stand-in for a VLM's mistakes, calibrated to the paper's Table I) over the ground-truth annotator"
        ),
        "{model_out}"
    );
    assert_eq!((plain.len(), model.len()), (1, 2));
    let f = |row: &serde_json::Value, key: &str| row[key].as_f64();
    // The plain annotator is its own ground truth; at 5 s.
    let plain = &plain[0];
    assert_eq!(f(plain, "unacceptable_paths"), Some(0.0), "{plain}");
    assert_eq!(f(plain, "reference_path_error"), Some(0.0), "{plain}");
    let t_plain = f(plain, "inference_time").expect("plain latency");
    assert!((t_plain - 5.0).abs() < 0.11, "{t_plain}");
    // Without MMVM the corridor's images carry numbers on the walls, and the
    // no-mmvm profile picks them (Table I: 91.3 % in the paper's corridors);
    // its latencies are drawn around Table I's 4.86 s.
    let max = |key: &str| {
        model
            .iter()
            .filter_map(|r| f(r, key))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(max("unacceptable_paths") > 0.0, "{model:?}");
    assert!(max("reference_path_error") > 0.1, "{model:?}");
    for row in &model {
        let t = f(row, "inference_time").expect("model latency");
        assert!((t - t_plain).abs() > 1e-3, "{t} vs {t_plain}");
        assert!(t > 1.0 && t < 25.0, "{t}");
    }
    let _ = std::fs::remove_dir_all(&base);
}
