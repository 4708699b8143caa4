//! `convoi check-config` on the shipped files and on broken ones.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn check(files: &[PathBuf]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .arg("check-config")
        .args(files)
        .output()
        .expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn shipped_configs_are_ok() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("config"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.push(repo().join("config/contexts/default.toml"));
    assert!(files.len() >= 3, "{files:?}");
    let (code, out) = check(&files);
    assert_eq!(code, 0, "{out}");
    assert_eq!(
        out.lines().filter(|l| l.ends_with(": ok")).count(),
        files.len(),
        "{out}"
    );
}

#[test]
fn broken_config_names_every_bad_key() {
    let dir = std::env::temp_dir().join(format!("convoi-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[robot]\nradius = 0.0\nwheel_count = 4\n[planner]\ndt = 7.0\nno_admissible = \"panic\"\n",
    )
    .unwrap();
    let (code, out) = check(std::slice::from_ref(&bad));
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("robot.wheel_count: unknown key"), "{out}");
    // A type error stops serde, so the enum problem is reported by line and key.
    assert!(out.contains("planner.no_admissible"), "{out}");

    std::fs::write(
        &bad,
        "[robot]\nradius = 0.0\nwheel_count = 4\n[planner]\ndt = 7.0\n",
    )
    .unwrap();
    let (code, out) = check(std::slice::from_ref(&bad));
    assert_eq!(code, 1, "{out}");
    for key in ["robot.radius", "robot.wheel_count", "planner.dt"] {
        assert!(out.contains(key), "{key} missing from:\n{out}");
    }
    assert!(out.contains("0 is out of range: allowed (0, 5]"), "{out}");

    // The catalogue a platform file points to is checked too.
    std::fs::write(&bad, "[contexts]\ncatalogue = \"nowhere.toml\"\n").unwrap();
    let (code, out) = check(std::slice::from_ref(&bad));
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("contexts.catalogue: cannot read"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn missing_file_is_reported() {
    let (code, out) = check(&[PathBuf::from("/nonexistent/convoi.toml")]);
    assert_eq!(code, 1);
    assert!(
        out.contains("cannot read /nonexistent/convoi.toml"),
        "{out}"
    );
}
