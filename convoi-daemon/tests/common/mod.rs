//! Shared test set-up. Each test file uses a part of it.
#![allow(dead_code)]

pub mod bag;
pub mod dds;
pub mod http;
pub mod netns;
pub mod process;
pub mod readme;
pub mod rooms;

use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `$var` as a path. `scripts/test-all` sets the variables the tests need;
/// without one the test fails saying so, unless
/// `CONVOI_SKIP_MISSING_TEST_ENV=1` asks for a skip (then `None`, said on
/// stderr): a plain `cargo test` never reports a test green that did not run.
pub fn test_env_path(var: &str) -> Option<PathBuf> {
    match std::env::var_os(var) {
        Some(v) => Some(PathBuf::from(v)),
        None if std::env::var_os("CONVOI_SKIP_MISSING_TEST_ENV").is_some_and(|v| v == "1") => {
            eprintln!("{var} is not set: skipped (CONVOI_SKIP_MISSING_TEST_ENV=1)");
            None
        }
        None => panic!(
            "{var} is not set: run ./scripts/test-all (it installs and sets what the tests need); \
             CONVOI_SKIP_MISSING_TEST_ENV=1 skips instead"
        ),
    }
}

/// The tiny CLIP test models (`models/gen_test_models.py`), if set up.
pub fn clip_test_models() -> Option<PathBuf> {
    test_env_path("CONVOI_CLIP_TEST_MODELS")
}

/// Writes the shipped TurtleBot 2 platform file to `dir/robot.toml`, its
/// catalogue path made absolute and then `edit` applied to the text, and
/// returns the file's path.
pub fn shipped_turtlebot(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    std::fs::create_dir_all(dir).expect("temp dir");
    let shipped = std::fs::read_to_string(repo().join("config/turtlebot2.toml")).expect("read");
    let catalogue = repo().join("config/contexts/default.toml");
    let text = edit(shipped.replace(
        "catalogue = \"contexts/default.toml\"",
        &format!("catalogue = {:?}", catalogue.display().to_string()),
    ));
    let path = dir.join("robot.toml");
    std::fs::write(&path, text).expect("write config");
    path
}

/// `text` with `name = value` lines added under its `[section]` header
/// (which must exist).
pub fn in_section(text: &str, section: &str, lines: &str) -> String {
    let header = format!("\n[{section}]\n");
    assert!(
        text.contains(&header),
        "the platform file has a [{section}] section"
    );
    text.replace(&header, &format!("{header}{lines}"))
}

/// The shipped TurtleBot 2 file on loopback, without a camera (plain DWA:
/// the test needs no VLM), in `dir`.
pub fn loopback_config(dir: &Path) -> std::path::PathBuf {
    let path = shipped_turtlebot(dir, |text| {
        text.replace("\ninterfaces = []", "\ninterfaces = [\"127.0.0.1\"]")
            .replace(
                "\nimage_transport = \"raw\"",
                "\nimage_transport = \"none\"",
            )
    });
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("\ninterfaces = [\"127.0.0.1\"]")
            && text.contains("\nimage_transport = \"none\""),
        "the shipped [ros] section changed: DDS must stay on loopback"
    );
    path
}

/// Kills the child when the test ends, however it ends.
pub struct Reap(pub std::process::Child);

impl Drop for Reap {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
