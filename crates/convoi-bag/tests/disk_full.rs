//! A full disk while recording: the cause is named (ENOSPC) in the
//! recorder's status, the file is given up as the failure left it (readable
//! up to its last complete chunk), messages meanwhile are counted, and once
//! there is space again a new file of the series is started and recording
//! resumes. Once through the writer's full-disk switch ([`DiskFull`]), once
//! on a real 2 MiB tmpfs (mounted in a temp dir and unmounted at the end:
//! that test needs root, and fails saying so without it). Every wait is
//! bounded (a minute at most), and putting a message never waits.

use convoi_bag::{
    Bag, BagOptions, DiskFull, Recorder, RecorderHandle, RecorderOptions, RecordingState,
    RecordingStatus, Series, SeriesOptions, Target,
};
use convoi_msgs::msgs;
use convoi_msgs::qos::Qos;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn scan(i: u64) -> msgs::LaserScan {
    msgs::LaserScan {
        // Different values each time: zstd cannot shrink them to nothing.
        ranges: (0..720)
            .map(|k| 1.0 + ((i * 7919 + k * 104_729) % 10_007) as f32 * 1e-3)
            .collect(),
        ..msgs::LaserScan::default()
    }
}

fn start(dir: &Path, disk_full: Option<DiskFull>) -> Recorder {
    let series = Series::start(SeriesOptions {
        directory: dir.to_path_buf(),
        prefix: "convoi".into(),
        bag: BagOptions {
            flush_interval: Duration::from_millis(50),
            disk_full,
            ..BagOptions::default()
        },
        max_bytes: None,
        max_duration: None,
    })
    .unwrap();
    Recorder::start_with(
        Target::Series(series),
        RecorderOptions {
            capacity: 10_000,
            ..RecorderOptions::default()
        },
    )
    .unwrap()
}

/// Puts a scan every 5 ms until `done` holds for the status (at most 60 s).
fn record_until(
    recorder: &Recorder,
    h: &RecorderHandle,
    next: &mut u64,
    what: &str,
    done: impl Fn(&RecordingStatus) -> bool,
) -> RecordingStatus {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let status = recorder.stats().status();
        if done(&status) {
            return status;
        }
        assert!(Instant::now() < deadline, "no {what} in 60 s: {status:?}");
        let t = 1_000_000_000 + *next * 10_000_000;
        h.ros("/scan", Qos::SensorData, t, t, scan(*next));
        *next += 1;
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    files
}

#[test]
fn a_full_disk_is_named_and_recording_resumes_in_a_new_file() {
    let dir = tempfile::tempdir().unwrap();
    let disk = DiskFull::default();
    let recorder = start(dir.path(), Some(disk.clone()));
    let h = recorder.handle().unwrap();
    h.metadata(
        "convoi.run",
        BTreeMap::from([("robot".into(), "t2".into())]),
    );
    let mut i = 0;
    let first = record_until(&recorder, &h, &mut i, "writing", |s| s.written >= 51);
    assert_eq!(first.state, RecordingState::Recording);
    let first_file = first.file.clone().unwrap();
    // Until those 50 scans (and the metadata) are on the disk: the recorder
    // closes a chunk when idle.
    let deadline = Instant::now() + Duration::from_secs(60);
    while Bag::read(&first_file).map_or(0, |b| b.messages.len()) < 50 {
        assert!(Instant::now() < deadline, "50 scans not on disk in 60 s");
        std::thread::sleep(Duration::from_millis(20));
    }

    disk.set(true);
    let full = record_until(&recorder, &h, &mut i, "retrying", |s| {
        s.state == RecordingState::Retrying
    });
    let error = full.error.clone().unwrap();
    assert!(
        error.contains("no space left on the device (ENOSPC"),
        "{error}"
    );
    assert_eq!(full.file.as_deref(), Some(first_file.as_path()));
    // The first try of a new file (after 1 s) fails too: the disk is still
    // full, and the file it began is removed.
    let tried = record_until(&recorder, &h, &mut i, "a retry", |s| s.retries >= 1);
    assert_eq!(tried.state, RecordingState::Retrying, "{tried:?}");
    assert!(tried.retry_in_s.is_some() && tried.failed > 0, "{tried:?}");
    assert_eq!(mcap_files(dir.path()), std::slice::from_ref(&first_file));

    disk.set(false);
    let back = record_until(&recorder, &h, &mut i, "resumed recording", |s| {
        s.state == RecordingState::Recording
    });
    assert!(back.error.is_none() && back.retries >= 2, "{back:?}");
    let second_file = back.file.clone().unwrap();
    assert_ne!(second_file, first_file);
    let written = back.written;
    record_until(&recorder, &h, &mut i, "writing again", |s| {
        s.written >= written + 50
    });
    let files = recorder.finish().unwrap();
    assert_eq!(files, [first_file.clone(), second_file.clone()]);

    // The given-up file: cut where the disk filled, read up to there.
    let cut = Bag::read(&first_file).unwrap();
    assert!(
        cut.truncated && cut.messages.len() >= 50,
        "{}",
        cut.messages.len()
    );
    // The new one: complete, with the metadata records again.
    let resumed = Bag::read(&second_file).unwrap();
    assert!(!resumed.truncated && resumed.messages.len() >= 50);
    assert_eq!(resumed.metadata_named("convoi.run").unwrap()["robot"], "t2");
}

/// A tmpfs mounted on a fresh temp dir, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(bytes: u64) -> Self {
        let dir = std::env::temp_dir().join(format!("convoi-disk-full-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}"), "tmpfs"])
            .arg(&dir)
            .output()
            .expect("run mount");
        assert!(
            out.status.success(),
            "this test needs root (CAP_SYS_ADMIN) to mount a {bytes}-byte tmpfs on {}: {}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        Self(dir)
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

#[test]
fn a_real_full_tmpfs_is_named_and_recording_resumes_once_space_is_freed() {
    let fs = Tmpfs::mount(2 << 20);
    let recorder = start(&fs.0, None);
    let h = recorder.handle().unwrap();
    let mut i = 0;
    // About 2.9 kB of CDR a scan: the 2 MiB fill within a few seconds.
    let full = record_until(&recorder, &h, &mut i, "a full disk", |s| {
        s.state == RecordingState::Retrying
    });
    let error = full.error.clone().unwrap();
    assert!(
        error.contains(
            "no space left on the device (ENOSPC: No space left on device (os error 28))"
        ),
        "{error}"
    );
    // Space freed: the file the disk filled with is removed.
    let first_file = full.file.clone().unwrap();
    std::fs::remove_file(&first_file).unwrap();
    let back = record_until(&recorder, &h, &mut i, "resumed recording", |s| {
        s.state == RecordingState::Recording
    });
    let second_file = back.file.clone().unwrap();
    assert_ne!(second_file, first_file);
    let written = back.written;
    record_until(&recorder, &h, &mut i, "writing again", |s| {
        s.written >= written + 20
    });
    let files = recorder.finish().unwrap();
    assert_eq!(files.last(), Some(&second_file));
    let resumed = Bag::read(&second_file).unwrap();
    assert!(!resumed.truncated && resumed.messages.len() >= 20);
    drop(fs);
}
