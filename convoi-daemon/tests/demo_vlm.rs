//! `convoi demo` with a configured provider: the simulator's queries go to a
//! real HTTP server on 127.0.0.1 playing an OpenAI-compatible VLM, and the
//! demo says so; without the key it falls back to the stand-in, saying why.

mod common;

use common::http::{openai_body, serve, serve_for};
use common::shipped_turtlebot;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const KEY: &str = "sk-convoi-demo-test-5eed5eed";
const KEY_VAR: &str = "CONVOI_TEST_DEMO_VLM_KEY";

/// The shipped TurtleBot 2 file with its [vlm] section (and what follows it)
/// replaced by one provider at `url`, in a fresh temp dir.
fn platform(name: &str, url: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-demo-vlm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    shipped_turtlebot(&dir, |text| {
        let head = &text[..text.find("\n[vlm]").expect("shipped file has [vlm]")];
        format!(
            "{head}\n[vlm]\ntimeout_s = 5.0\nmin_interval_s = 0.0\nmax_retries = 0\n\n[[vlm.provider]]\nname = \"local test\"\nbase_url = \"{url}/v1\"\nmodel = \"gpt-4o\"\napi_key_env = \"{KEY_VAR}\"\n"
        )
    });
    dir
}

fn demo(dir: &Path, key: Option<&str>, timeout: &str) -> (bool, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_convoi"));
    cmd.args([
        "demo",
        "--scenario",
        "corridor_right",
        "--timeout",
        timeout,
        "--config",
    ])
    .arg(dir.join("robot.toml"))
    .arg("--out")
    .arg(dir.join("out"))
    .env("RUST_LOG", "debug")
    .env_remove(KEY_VAR);
    if let Some(k) = key {
        cmd.env(KEY_VAR, k);
    }
    let out = cmd.output().expect("run convoi demo");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn demo_asks_the_configured_provider_over_http() {
    // Marker 1 is the nearest row's leftmost number: always on the image. It
    // lies within d_thresh, so the robot asks again after every answer.
    let (url, requests) = serve_for(200, openai_body("[1]"), 500, Duration::from_secs(300));
    let dir = platform("live", &url);
    let (ok, out, err) = demo(&dir, Some(KEY), "15");
    assert!(ok, "stdout:\n{out}\nstderr:\n{err}");
    assert!(
        out.contains("VLM: the configured VLM: local test"),
        "stdout:\n{out}"
    );
    assert!(!out.contains("stand-in for the VLM"), "stdout:\n{out}");
    // The tables say they show the method with a real VLM.
    let md = std::fs::read_to_string(dir.join("out/metrics.md")).expect("metrics.md");
    assert!(
        md.contains("— the method with a real VLM (the configured VLM: local test"),
        "{md}"
    );
    let got: Vec<(String, String)> = requests.try_iter().collect();
    assert!(!got.is_empty(), "the provider was never asked");
    for (head, body) in &got {
        assert!(head.starts_with("POST /v1/chat/completions"), "{head}");
        assert!(head.contains(&format!("Bearer {KEY}")), "{head}");
        assert!(body.contains("data:image/jpeg;base64,"), "no image sent");
    }
    // The answers became the run's queries, and the key is nowhere in the output.
    let metrics = std::fs::read_to_string(dir.join("out/metrics.json")).expect("metrics.json");
    let m: serde_json::Value = serde_json::from_str(&metrics).expect("json");
    let queries = m[0]["queries"].as_u64().expect("queries of the convoi run");
    assert_eq!(queries as usize, got.len(), "{metrics}\n{out}");
    for text in [&out, &err, &metrics] {
        assert!(!text.contains(KEY), "the API key leaked");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_without_the_key_uses_the_stand_in_and_says_why() {
    let (url, requests) = serve(200, openai_body("[1]"), 1);
    let dir = platform("nokey", &url);
    let (ok, out, err) = demo(&dir, None, "2");
    assert!(ok, "stdout:\n{out}\nstderr:\n{err}");
    assert!(
        out.contains("ground-truth annotator (a stand-in for the VLM"),
        "stdout:\n{out}"
    );
    assert!(
        out.contains("note: using the stand-in because the configured VLM cannot be used")
            && out.contains(KEY_VAR),
        "stdout:\n{out}"
    );
    assert!(requests.recv_timeout(Duration::from_millis(200)).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every byte `convoi demo` leaves behind: stdout, stderr (at debug level),
/// and each file of its output directory, recordings decompressed.
fn everything_written(dir: &Path, out: &str, err: &str) -> Vec<(String, Vec<u8>)> {
    let mut all = vec![
        ("stdout".to_string(), out.as_bytes().to_vec()),
        ("stderr".to_string(), err.as_bytes().to_vec()),
    ];
    let mut stack = vec![dir.join("out")];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("the output directory") {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let name = path.display().to_string();
            if path.extension().is_some_and(|x| x == "mcap") {
                let bag = convoi_bag::Bag::read(&path).expect("a readable recording");
                for topic in bag.topics().keys() {
                    for m in bag.on(topic) {
                        all.push((format!("{name} {topic}"), m.data.clone()));
                    }
                }
                for m in &bag.metadata {
                    all.push((format!("{name} metadata"), format!("{m:?}").into_bytes()));
                }
            }
            all.push((name, std::fs::read(&path).unwrap()));
        }
    }
    all
}

#[test]
fn the_key_is_in_no_output_on_any_failure_path() {
    fn contains(haystack: &[u8], needle: &[u8]) -> bool {
        haystack.windows(needle.len()).any(|w| w == needle)
    }
    let echo = format!("I was told the key {KEY}. Path: [1]");
    for (what, status, body) in [
        (
            "a server that echoes the key in its answer",
            200,
            openai_body(&echo),
        ),
        (
            "a wrong key, quoted back in the 401",
            401,
            format!(
                r#"{{"error": {{"message": "Incorrect API key provided: {KEY}", "type": "invalid_request_error"}}}}"#
            ),
        ),
        (
            "a server error that quotes the request",
            500,
            format!(r#"{{"error": "upstream rejected Authorization: Bearer {KEY}"}}"#),
        ),
    ] {
        let (url, requests) = serve_for(status, body, 200, Duration::from_secs(120));
        let dir = platform(&format!("leak-{status}"), &url);
        let (ok, out, err) = demo(&dir, Some(KEY), "8");
        assert!(ok, "{what}: stdout:\n{out}\nstderr:\n{err}");
        assert!(requests.try_iter().count() > 0, "{what}: never asked");
        let written = everything_written(&dir, &out, &err);
        assert!(written.len() > 5, "{what}: {} outputs", written.len());
        for (name, bytes) in &written {
            assert!(
                !contains(bytes, KEY.as_bytes()),
                "{what}: the key is in {name}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
