//! Writes the generated seeds of fuzz/corpus/ (the CDR messages, the MCAP
//! files, the images, the VLM answers and bodies, the scan JSON) with the
//! project's own encoders. The config and scenario seeds are copies of the
//! repository's files (see docs/fuzzing.md). Run from fuzz/:
//!
//! ```sh
//! cargo +nightly run --example make_seeds
//! ```
//!
//! Not a fuzz target: `cargo fuzz build` does not build it.

use convoi_bag::{BagOptions, BagWriter};
use convoi_core::frames::Pose2;
use convoi_core::odometry::Odometry;
use convoi_core::planner::Command;
use convoi_core::scan::LaserScan;
use convoi_core::time::Stamp;
use convoi_msgs::msgs::{self, RosMessage};
use convoi_msgs::qos::Qos;
use convoi_msgs::{cdr, convert};
use std::collections::BTreeMap;
use std::path::Path;

fn write(target: &str, name: &str, bytes: &[u8]) {
    let dir = Path::new("corpus").join(target);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("seed-{name}")), bytes).unwrap();
}

fn with_byte(b: u8, rest: &[u8]) -> Vec<u8> {
    let mut v = vec![b];
    v.extend_from_slice(rest);
    v
}

fn scan(beams: usize) -> LaserScan {
    let inc = std::f32::consts::TAU / beams as f32;
    LaserScan {
        angle_min: -std::f32::consts::PI,
        angle_max: std::f32::consts::PI - inc,
        angle_increment: inc,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 30.0,
        ranges: (0..beams)
            .map(|i| match i % 9 {
                0 => f32::INFINITY,
                4 => f32::NAN,
                7 => f32::NEG_INFINITY,
                _ => 0.8 + i as f32 * 0.05,
            })
            .collect(),
        intensities: vec![],
    }
}

fn png(img: &image::DynamicImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn jpeg(img: &image::RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode_image(img)
        .unwrap();
    out
}

fn rgb(w: u32, h: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 40) as u8, 128])
    })
}

fn cdr_seeds() {
    let t = Stamp(1_700_000_000_123_456_789);
    let s = scan(36);
    let odom = Odometry {
        pose: Pose2::new(1.5, -0.5, 0.3),
        v: 0.4,
        w: -0.1,
    };
    let odom_msg = convert::odometry_to_msg(t, "odom", "base_link", &odom);
    let goal = msgs::PoseStamped {
        header: convert::header(t, "odom"),
        pose: convert::pose3(Pose2::new(8.0, 1.0, 0.0)),
    };
    let camera_info = msgs::CameraInfo {
        header: convert::header(t, "camera_optical"),
        height: 480,
        width: 640,
        distortion_model: "plumb_bob".into(),
        d: vec![0.1, -0.05, 0.0, 0.0, 0.0],
        k: [525.0, 0.0, 320.0, 0.0, 525.0, 240.0, 0.0, 0.0, 1.0],
        ..msgs::CameraInfo::default()
    };
    let cmd = Command { v: 0.3, w: 0.2 };
    let seeds: Vec<(u8, &str, Vec<u8>)> = vec![
        (
            0,
            "laserscan",
            cdr::encode(&convert::scan_to_msg(t, "laser", &s)).unwrap(),
        ),
        (1, "odometry", cdr::encode(&odom_msg).unwrap()),
        (
            2,
            "image-rgb8",
            cdr::encode(&convert::image_to_msg(t, "camera", &rgb(4, 3))).unwrap(),
        ),
        (
            3,
            "compressed-png",
            cdr::encode(&msgs::CompressedImage {
                header: convert::header(t, "camera"),
                format: "png".into(),
                data: png(&image::DynamicImage::ImageRgb8(rgb(8, 8))),
            })
            .unwrap(),
        ),
        (
            3,
            "compressed-jpeg",
            cdr::encode(&convert::compressed_jpeg(t, "camera", jpeg(&rgb(16, 8)))).unwrap(),
        ),
        (4, "posestamped", cdr::encode(&goal).unwrap()),
        (
            5,
            "tfmessage",
            cdr::encode(&convert::tf_from_odometry(&odom_msg)).unwrap(),
        ),
        (6, "camerainfo", cdr::encode(&camera_info).unwrap()),
        (7, "twist", cdr::encode(&convert::twist(cmd)).unwrap()),
        (
            8,
            "twiststamped",
            cdr::encode(&convert::twist_stamped(t, "base_link", cmd)).unwrap(),
        ),
        (
            9,
            "string",
            cdr::encode(&convert::string_msg("corridor")).unwrap(),
        ),
        (
            10,
            "path",
            cdr::encode(&convert::path_msg(
                t,
                "odom",
                &[(0.0, 0.0), (1.0, -0.5), (2.0, -0.9)],
            ))
            .unwrap(),
        ),
    ];
    for (b, name, bytes) in seeds {
        write("cdr_messages", name, &with_byte(b, &bytes));
    }
}

fn mcap_seeds() {
    let dir = std::env::temp_dir().join(format!("convoi-make-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for compress in [true, false] {
        let path = dir.join("seed.mcap");
        let options = BagOptions {
            compress,
            ..BagOptions::default()
        };
        let mut w = BagWriter::create(&path, options).unwrap();
        w.ros_channel("/scan", &msgs::LaserScan::type_name(), Qos::SensorData)
            .unwrap();
        w.ros_channel("/goal_pose", &msgs::PoseStamped::type_name(), Qos::Latched)
            .unwrap();
        w.json_channel(
            "/convoi/decisions",
            "convoi.Decision",
            "{\"type\":\"object\"}",
        )
        .unwrap();
        w.metadata(
            "convoi.sim",
            BTreeMap::from([("scenario".to_string(), "corridor_right".to_string())]),
        )
        .unwrap();
        for i in 0..3u64 {
            let t = 1_000_000_000 + i * 100_000_000;
            let msg = convert::scan_to_msg(Stamp(t as i64), "laser", &scan(8));
            w.write("/scan", t + 5, t, &cdr::encode(&msg).unwrap())
                .unwrap();
        }
        let goal = msgs::PoseStamped {
            header: convert::header(Stamp(1_050_000_000), "odom"),
            pose: convert::pose3(Pose2::new(8.0, 0.0, 0.0)),
        };
        w.write(
            "/goal_pose",
            1_050_000_001,
            1_050_000_000,
            &cdr::encode(&goal).unwrap(),
        )
        .unwrap();
        w.write(
            "/convoi/decisions",
            1_060_000_000,
            1_060_000_000,
            br#"{"kind":"query","t":1.06,"markers":12}"#,
        )
        .unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let name = if compress { "zstd" } else { "plain" };
        write("mcap_read", &format!("{name}.mcap"), &bytes);
        if !compress {
            // Cut short, as a killed writer leaves it.
            write("mcap_read", "cut.mcap", &bytes[..bytes.len() * 2 / 3]);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn image_seeds() {
    write(
        "image_decode",
        "rgb.png",
        &with_byte(0, &png(&image::DynamicImage::ImageRgb8(rgb(8, 6)))),
    );
    let la = image::DynamicImage::ImageLumaA8(image::GrayAlphaImage::from_fn(5, 4, |x, y| {
        image::LumaA([(x * 50) as u8, (y * 60) as u8])
    }));
    write("image_decode", "graya.png", &with_byte(1, &png(&la)));
    write("image_decode", "rgb.jpg", &with_byte(2, &jpeg(&rgb(16, 8))));
    write(
        "image_decode",
        "rgb-guessed.jpg",
        &with_byte(0, &jpeg(&rgb(9, 7))),
    );
}

fn vlm_seeds() {
    let answers: [(&str, u16, &str); 6] = [
        ("json", 12, "[2, 5, 8]"),
        ("prose", 12, "I'd go 3, then 7 and 8, keeping right."),
        ("ranges", 20, "Marker 2-5, then 9 to 11 and 14..12."),
        (
            "think",
            12,
            "<think>maybe [1, 2]</think>\n```json\n[4, 6, 9]\n```",
        ),
        ("repeats", 8, "{\"path\": [1, 2, 1, 2, 3.0, 2.5, 3rd]}"),
        ("none", 6, "No path is safe: everything is blocked."),
    ];
    for (name, markers, text) in answers {
        let mut v = vec![0];
        v.extend_from_slice(&markers.to_le_bytes());
        v.extend_from_slice(text.as_bytes());
        write("vlm_answer", &format!("answer-{name}"), &v);
    }
    let bodies: [(&str, u8, &str); 4] = [
        (
            "openai",
            2,
            r#"{"id":"c1","choices":[{"index":0,"message":{"role":"assistant","content":"[1, 4, 7]"},"finish_reason":"stop"}],"usage":{"prompt_tokens":812,"completion_tokens":9,"total_tokens":821}}"#,
        ),
        (
            "openai-error",
            2,
            r#"{"error":{"message":"Incorrect API key provided: sk-fuzz-key-0123456789.","type":"invalid_request_error"}}"#,
        ),
        (
            "gemini",
            3,
            r#"{"candidates":[{"content":{"parts":[{"text":"thinking","thought":true},{"text":"[3, 6]"}],"role":"model"},"finishReason":"STOP"}],"usageMetadata":{"promptTokenCount":700,"candidatesTokenCount":5,"totalTokenCount":705}}"#,
        ),
        (
            "gemini-blocked",
            3,
            r#"{"promptFeedback":{"blockReason":"SAFETY"}}"#,
        ),
    ];
    for (name, kind, body) in bodies {
        let mut v = vec![kind];
        v.extend_from_slice(&12u16.to_le_bytes());
        v.extend_from_slice(body.as_bytes());
        write("vlm_answer", &format!("body-{name}"), &v);
    }
}

fn scan_json_seeds() {
    write(
        "scan_json",
        "scan.json",
        serde_json::to_string(&scan(72)).unwrap().as_bytes(),
    );
    // As Python's json.dumps writes non-finite values, and with fields left out.
    write(
        "scan_json",
        "python.json",
        br#"{"angle_min": -1.57, "angle_max": 1.57, "angle_increment": 0.28545454, "range_min": 0.1, "range_max": 10.0, "ranges": [1.0, NaN, Infinity, -Infinity, null, "inf", 2.5, 0.05, 12.0, 3.25, 3.5, 4.0]}"#,
    );
}

fn main() {
    cdr_seeds();
    mcap_seeds();
    image_seeds();
    vlm_seeds();
    scan_json_seeds();
}
