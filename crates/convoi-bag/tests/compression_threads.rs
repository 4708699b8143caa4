//! Compression runs on the writing thread only: the mcap crate would start
//! a zstd worker per CPU, the control thread's core included. (A test binary
//! of its own: other tests' threads would change the count.)

use convoi_bag::BagOptions;
use convoi_msgs::msgs;
use convoi_msgs::qos::Qos;

fn scan(i: u64) -> msgs::LaserScan {
    msgs::LaserScan {
        ranges: vec![1.0 + i as f32 * 0.01; 720],
        ..msgs::LaserScan::default()
    }
}

/// Threads of this process (Linux).
fn threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .map(|d| d.count())
        .unwrap_or(0)
}

#[test]
fn compression_runs_on_the_writing_thread_only() {
    let dir = tempfile::tempdir().unwrap();
    let before = threads();
    assert!(before >= 1, "/proc/self/task is readable");
    let mut w =
        convoi_bag::BagWriter::create(&dir.path().join("t.mcap"), BagOptions::default()).unwrap();
    w.ros_channel("/scan", "sensor_msgs/msg/LaserScan", Qos::SensorData)
        .unwrap();
    let bytes = convoi_msgs::cdr::encode(&scan(1)).unwrap();
    // About 6 MB: several 1 MB chunks compressed.
    for i in 0..2000u64 {
        w.write("/scan", i, i, &bytes).unwrap();
        if i % 400 == 0 {
            w.flush().unwrap();
        }
    }
    let during = threads();
    w.finish().unwrap();
    assert_eq!(during, before, "the writer started threads of its own");
}
