//! The recorder's targets: a series of files cut at a size limit, each
//! complete on its own with the metadata records; topics left out of the
//! file; a tap that sees every message, file or not.

use convoi_bag::{Bag, BagOptions, Recorder, RecorderOptions, Series, SeriesOptions, Tap, Target};
use convoi_msgs::msgs;
use convoi_msgs::qos::Qos;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

fn scan(i: u64) -> msgs::LaserScan {
    msgs::LaserScan {
        ranges: vec![1.0 + i as f32 * 0.01; 720],
        ..msgs::LaserScan::default()
    }
}

#[test]
fn a_series_starts_a_new_complete_file_at_its_size_limit() {
    let dir = tempfile::tempdir().unwrap();
    let series = Series::start(SeriesOptions {
        directory: dir.path().join("rec"),
        prefix: "convoi".into(),
        bag: BagOptions::default(),
        // One scan is about 2.9 kB of CDR: about 34 scans per file.
        max_bytes: Some(100_000),
        max_duration: None,
    })
    .unwrap();
    let recorder = Recorder::start_with(
        Target::Series(series),
        RecorderOptions {
            capacity: 10_000,
            exclude: ["/convoi/status".to_string()].into(),
            tap: None,
            on_start: None,
        },
    )
    .unwrap();
    let h = recorder.handle().unwrap();
    h.metadata(
        "convoi.run",
        BTreeMap::from([("scenario".to_string(), "corridor".to_string())]),
    );
    for i in 0..200u64 {
        let t = 1_000_000_000 + i * 100_000_000;
        h.ros("/scan", Qos::SensorData, t, t, scan(i));
        h.ros(
            "/convoi/status",
            Qos::Latched,
            t,
            t,
            convoi_msgs::convert::string_msg("{}"),
        );
    }
    let stats = recorder.stats();
    let files = recorder.finish().unwrap();
    assert_eq!(stats.dropped.load(std::sync::atomic::Ordering::Relaxed), 0);
    assert!(
        files.len() >= 5,
        "200 scans of 2.9 kB in 100 kB files: {files:?}"
    );
    assert_eq!(
        stats.files.load(std::sync::atomic::Ordering::Relaxed) as usize,
        files.len()
    );
    let mut scans = 0;
    let mut last_time = 0;
    for f in &files {
        let bag = Bag::read(f).unwrap();
        assert!(!bag.truncated, "{} is complete", f.display());
        assert_eq!(
            bag.metadata_named("convoi.run")
                .map(|m| m["scenario"].as_str()),
            Some("corridor"),
            "{} carries the metadata",
            f.display()
        );
        assert_eq!(
            bag.on("/convoi/status").count(),
            0,
            "excluded topic recorded"
        );
        let n = bag.on("/scan").count();
        assert!(n >= 1);
        // The files follow one another in time.
        let first = bag.messages.first().unwrap().log_time;
        assert!(first > last_time);
        last_time = bag.messages.last().unwrap().log_time;
        scans += n;
    }
    assert_eq!(scans, 200, "every scan is in exactly one file");
}

#[derive(Clone, Default)]
struct Seen(Arc<Mutex<Vec<Sighting>>>);

/// What the tap saw of one message: topic, type or schema name, size, and
/// the QoS of a ROS message (`None` for JSON).
type Sighting = (String, String, usize, Option<Qos>);

impl Tap for Seen {
    fn ros(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos: Qos,
        _t: u64,
        cdr: &[u8],
    ) {
        assert!(definition.contains("float32[] ranges"), "{definition}");
        self.0
            .lock()
            .unwrap()
            .push((topic.into(), type_name.into(), cdr.len(), Some(qos)));
    }
    fn json(&mut self, topic: &str, schema_name: &str, _schema: &str, _t: u64, json: &[u8]) {
        self.0
            .lock()
            .unwrap()
            .push((topic.into(), schema_name.into(), json.len(), None));
    }
}

#[test]
fn the_tap_sees_every_message_even_without_a_file() {
    let seen = Seen::default();
    let recorder = Recorder::start_with(
        Target::None,
        RecorderOptions {
            capacity: 100,
            exclude: Default::default(),
            tap: Some(Box::new(seen.clone())),
            on_start: None,
        },
    )
    .unwrap();
    let h = recorder.handle().unwrap();
    for i in 0..9u64 {
        h.ros("/scan", Qos::SensorData, i, i, scan(i));
    }
    // The QoS a message was offered with reaches the tap (the live view
    // latches transient-local topics).
    h.ros("/scan_latched", Qos::Latched, 9, 9, scan(9));
    h.json(
        "/convoi/decisions",
        "convoi.Decision",
        "{}",
        11,
        "{\"kind\":\"query\",\"t\":0}".into(),
    );
    let files = recorder.finish().unwrap();
    assert!(files.is_empty());
    let seen = seen.0.lock().unwrap();
    assert_eq!(seen.len(), 11);
    assert_eq!(seen[0].0, "/scan");
    assert_eq!(seen[0].1, "sensor_msgs/msg/LaserScan");
    assert_eq!(
        seen[0].2,
        convoi_msgs::cdr::encode(&scan(0)).unwrap().len(),
        "the CDR as recorded"
    );
    assert_eq!(seen[0].3, Some(Qos::SensorData));
    assert_eq!(
        (seen[9].0.as_str(), seen[9].3),
        ("/scan_latched", Some(Qos::Latched))
    );
    assert_eq!(seen[10].1, "convoi.Decision");
}
