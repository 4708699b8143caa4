//! `convoi mark` on a rendered corridor and a synthetic scan.

use convoi_core::config::parse_platform;
use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use convoi_core::synthetic::{LidarModel, Shape, corridor, render_corridor, scan};
use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn convoi(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .output()
        .expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn marks_a_corridor_frame_and_writes_png_and_table() {
    let dir = std::env::temp_dir().join(format!("convoi-mark-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = repo().join("config/turtlebot2.toml");
    let platform = parse_platform(&std::fs::read_to_string(&config).unwrap()).unwrap();
    let camera = platform.camera.model();
    // Half-size image: the homography is scaled to it.
    let people = [((3.0, -0.5), 0.25)];
    let full = render_corridor(&camera, 1.5, &people);
    let image = image::imageops::resize(&full, 640, 360, image::imageops::FilterType::Triangle);
    let image_path = dir.join("frame.png");
    image.save(&image_path).unwrap();
    let mut world = corridor(1.5);
    world.push(Shape::Circle {
        center: people[0].0,
        radius: people[0].1,
    });
    let scan_path = dir.join("scan.json");
    let s = scan(&world, Pose2::default(), &LidarModel::full_circle(720));
    std::fs::write(&scan_path, serde_json::to_string(&s).unwrap()).unwrap();
    let out = dir.join("marked.png");
    // convoi mark on `image` and this scan, writing `out`.
    let mark = |image: &std::path::Path, out: &std::path::Path| {
        convoi(&[
            "mark".as_ref(),
            "--config".as_ref(),
            config.as_os_str(),
            "--image".as_ref(),
            image.as_os_str(),
            "--scan".as_ref(),
            scan_path.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
    };
    let (code, stdout, stderr) = mark(&image_path, &out);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let marked = image::open(&out).unwrap().to_rgb8();
    assert_eq!(marked.dimensions(), (640, 360));
    assert_ne!(marked, image, "nothing was drawn");
    let table: MarkerTable =
        serde_json::from_str(&std::fs::read_to_string(dir.join("marked.json")).unwrap()).unwrap();
    assert_eq!(table.image_size, (640, 360));
    assert!(!table.markers.is_empty());
    assert!(
        table
            .markers
            .iter()
            .all(|m| m.pixel.0 < 640.0 && m.pixel.1 < 360.0)
    );
    assert!(
        stdout.contains(&format!("{} markers", table.len())),
        "{stdout}"
    );

    // A frame of another aspect ratio is refused with both sizes named.
    let square = image::RgbImage::new(300, 300);
    let square_path = dir.join("square.png");
    square.save(&square_path).unwrap();
    let (code, _, stderr) = mark(&square_path, &out);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("300×300") && stderr.contains("1280×720"),
        "{stderr}"
    );

    // A broken scan names the file and the problem.
    std::fs::write(
        &scan_path,
        r#"{"angle_min": 0, "angle_increment": 0, "range_min": 0, "range_max": 5, "ranges": [1]}"#,
    )
    .unwrap();
    let (code, _, stderr) = mark(&image_path, &out);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("scan.json") && stderr.contains("angle_increment"),
        "{stderr}"
    );
    // Scans that would make everything look free are no scan: empty ranges,
    // all NaN, fewer ranges than the angles imply. Each is an error that says so.
    for (ranges, expect) in [
        ("[]", "ranges is empty"),
        (
            "[NaN, NaN, NaN, NaN, null, null, null, null]",
            "8 of 8 beams without information",
        ),
        (
            "[2.0, 2.0]",
            "ranges has 2 beams, but angle_min = -0.35, angle_max = 0.35, angle_increment = 0.1 imply 8",
        ),
    ] {
        std::fs::write(
            &scan_path,
            format!(
                r#"{{"angle_min": -0.35, "angle_max": 0.35, "angle_increment": 0.1, "range_min": 0.1, "range_max": 8, "ranges": {ranges}}}"#
            ),
        )
        .unwrap();
        let (code, stdout, stderr) = mark(&image_path, &out);
        assert_eq!(code, 1, "{ranges}: {stdout}");
        assert!(
            stderr.contains("scan.json is unusable") && stderr.contains(expect),
            "{ranges}: {stderr}"
        );
    }
    // A file may leave angle_max out: it is taken from ranges (issue #21
    // item 1); a range_max too short for the robot to stop is refused (item 2).
    std::fs::write(
        &scan_path,
        r#"{"angle_min": -0.35, "angle_increment": 0.1, "range_min": 0.1, "range_max": 8, "ranges": [2, 2, 2, 2, 2, 2, 2, 2]}"#,
    )
    .unwrap();
    let (code, stdout, stderr) = mark(&image_path, &out);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    std::fs::write(
        &scan_path,
        r#"{"angle_min": -0.35, "angle_increment": 0.1, "range_min": 0.0, "range_max": 0.01, "ranges": [2, 2, 2, 2, 2, 2, 2, 2]}"#,
    )
    .unwrap();
    let (code, _, stderr) = mark(&image_path, &out);
    assert_eq!(code, 1);
    assert!(stderr.contains("range_max = 0.01 m: below the"), "{stderr}");
    // An --out whose table (.json beside it) would be the scan is refused,
    // and the scan is left as it was (it used to be overwritten).
    let scan_text = std::fs::read_to_string(&scan_path).unwrap();
    let clash = dir.join("scan.png");
    let (code, _, stderr) = mark(&image_path, &clash);
    assert_ne!(code, 0);
    assert!(stderr.contains("would overwrite --scan"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&scan_path).unwrap(), scan_text);
    assert!(!clash.exists());
    // Nor may --out be the image itself.
    let (code, _, stderr) = mark(&image_path, &image_path);
    assert_ne!(code, 0);
    assert!(stderr.contains("would overwrite --image"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}
