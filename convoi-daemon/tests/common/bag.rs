//! The Python MCAP peers of tests/bag/ (scripts/bag-test-env.sh installs them).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The venv's python and tests/bag/; a test fails without them.
pub fn bag_python() -> (String, PathBuf) {
    let py = std::env::var("CONVOI_BAG_PYTHON")
        .expect("CONVOI_BAG_PYTHON is not set: run scripts/test-all");
    let dir = std::env::var("CONVOI_BAG_PEER_DIR")
        .expect("CONVOI_BAG_PEER_DIR is not set: run scripts/test-all");
    (py, PathBuf::from(dir))
}

/// `read_bag.py FILE` (the Python `mcap` reader, every message decoded with
/// `mcap-ros2-support`) → its JSON report.
pub fn read_with_python(file: &Path) -> Value {
    let (py, dir) = bag_python();
    let out = Command::new(py)
        .arg(dir.join("read_bag.py"))
        .arg(file)
        .output()
        .expect("run read_bag.py");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "read_bag.py: {e}\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// `make_bags.py DIR FLAGS…`: bags from `rosbags` and `mcap-ros2-support`.
pub fn make_bags(dir: &Path, flags: &[&str]) {
    let (py, peers) = bag_python();
    let out = Command::new(py)
        .arg(peers.join("make_bags.py"))
        .arg(dir)
        .args(flags)
        .output()
        .expect("run make_bags.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The decision records of `bag` (`/convoi/decisions`), parsed; a record
/// that is not JSON fails the test.
pub fn decisions(bag: &convoi_bag::Bag) -> Vec<Value> {
    bag.on("/convoi/decisions")
        .map(|m| serde_json::from_slice(&m.data).expect("decision JSON"))
        .collect()
}

/// The one MCAP file in `dir` (a test fails unless there is exactly one).
pub fn only_recording(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("the recording directory exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert_eq!(
        files.len(),
        1,
        "one recording in {}: {files:?}",
        dir.display()
    );
    files[0].clone()
}
