//! Shared test set-up. Each test file uses a part of it.
#![allow(dead_code)]

pub mod http;

use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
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
