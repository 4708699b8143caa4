//! `convoi eval` records every run as MCAP (`runs/<scenario>-<method>-seed<N>.mcap`)
//! in the form `convoi run --record` writes; a recorded CoNVOI run replays
//! through the whole pipeline with the annotator bit for bit — with the
//! latency the eval used, read from the recording — and `--no-record`
//! writes none.

mod common;

use std::process::Command;

fn convoi(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .output()
        .expect("run convoi")
}

#[test]
fn eval_records_each_run_and_a_recorded_run_replays() {
    let out = std::env::temp_dir().join(format!("convoi-eval-record-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.display().to_string();
    // A latency other than the platform's t_query: the replay must read it from the file.
    let r = convoi(&[
        "eval",
        "--scenarios",
        "corridor_right",
        "--methods",
        "convoi",
        "dwa",
        "--latency",
        "3.5",
        "--out",
        &o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.join("eval.md").exists());
    for (file, method) in [
        ("corridor_right-convoi-seed1.mcap", "convoi"),
        ("corridor_right-dwa-seed1.mcap", "dwa"),
    ] {
        let bag = convoi_bag::Bag::read(&out.join("runs").join(file)).expect("the run's recording");
        assert!(!bag.truncated);
        let meta = bag
            .metadata_named("convoi.simulation")
            .expect("simulation metadata");
        assert_eq!(meta["scenario"], "corridor_right");
        assert_eq!(meta["method"], method);
        assert_eq!(meta["seed"], "1");
        assert!(bag.on("/cmd_vel").count() > 100, "{file}");
    }
    // convoi bag info shows the run's metadata.
    let info = convoi(&[
        "bag",
        "info",
        "--json",
        &out.join("runs/corridor_right-convoi-seed1.mcap")
            .display()
            .to_string(),
    ]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).expect("bag info JSON");
    assert_eq!(info["metadata"][0]["name"], "convoi.simulation", "{info}");
    assert_eq!(
        info["metadata"][0]["entries"]["annotator_latency_s"], "3.5",
        "{info}"
    );
    let replay = convoi(&[
        "replay",
        "--json",
        "--vlm",
        "annotator",
        "--config",
        &common::repo()
            .join("config/turtlebot2.toml")
            .display()
            .to_string(),
        &out.join("runs/corridor_right-convoi-seed1.mcap")
            .display()
            .to_string(),
    ]);
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert!(s["compared"].as_u64().unwrap() > 100, "{s}");
    assert_eq!(s["identical"], s["compared"], "{s}");
    let answer_latency = {
        let bag =
            convoi_bag::Bag::read(&out.join("runs/corridor_right-convoi-seed1.mcap")).unwrap();
        common::bag::decisions(&bag)
            .into_iter()
            .find(|d| d["kind"] == "answer")
            .and_then(|d| d["latency"].as_f64())
            .expect("an answer")
    };
    assert!((answer_latency - 3.5).abs() < 1e-6, "{answer_latency}");

    let none = out.join("none");
    let r = convoi(&[
        "eval",
        "--scenarios",
        "corridor_right",
        "--methods",
        "dwa",
        "--no-record",
        "--out",
        &none.display().to_string(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!none.join("runs").exists());
    let _ = std::fs::remove_dir_all(&out);
}
