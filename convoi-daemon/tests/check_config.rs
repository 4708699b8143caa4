//! `convoi check-config` on the shipped files and on broken ones, and the
//! mode it names.

mod common;

use common::{clip_test_models, in_section, repo, shipped_turtlebot, test_env_path};
use std::path::PathBuf;
use std::process::Command;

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
        out.lines()
            .filter(|l| l.ends_with(": ok") || l.contains(": ok, runs "))
            .count(),
        files.len(),
        "{out}"
    );
}

#[test]
fn every_problem_of_a_file_is_reported_in_one_pass() {
    // One of each kind, and two type errors in one section. Before, a type
    // error hid the other type errors of its section and the catalogue.
    let dir = std::env::temp_dir().join(format!("convoi-check-all-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[robot]\nradius = 0.0\nwheel_count = 4\nmax_linear_velocity = \"fast\"\n\
         [planner]\ndt = 7.0\nno_admissible = \"panic\"\n\
         [grid]\nsize = 10\n\
         [ros]\nscan_topic = 5\nodom_topic = 6\ninterfaces = [\"192.0.2.1\"]\n\
         [vlm]\napi_key = \"sk-not-a-key\"\n\
         [contexts]\ncatalogue = \"nowhere.toml\"\n\
         [robto]\nx = 1\n",
    )
    .unwrap();
    let (code, out) = check(std::slice::from_ref(&bad));
    assert_eq!(code, 1, "{out}");
    let expected = [
        // unknown section and unknown key
        "robto: unknown section",
        "robot.wheel_count: unknown key",
        // type errors, two in one section, each with its line
        "robot.max_linear_velocity: invalid type: string \"fast\", expected f64 (line 4)",
        "planner.no_admissible: unknown value `panic`",
        "ros.scan_topic: invalid type: integer `5`, expected a string (line 11)",
        "ros.odom_topic: invalid type: integer `6`, expected a string (line 12)",
        // a key where the API key was pasted
        "vlm.api_key: unknown key: the API key never goes in the config file",
        // values out of range, a rule between keys
        "robot.radius: 0 is out of range: allowed (0, 5]",
        "planner.dt: 7 is out of range: allowed [0.005, 3]",
        "grid.size: 10 cells × 0.05 m cover 0.25 m around the robot",
        // what the file names but this host lacks
        "contexts.catalogue: cannot read context catalogue",
        "ros.interfaces[0]: 192.0.2.1 is not an address of this host",
    ];
    for e in expected {
        assert!(
            out.lines().any(|l| l.trim_start().starts_with(e)),
            "{e:?} missing from:\n{out}"
        );
    }
    assert!(
        out.contains(&format!("{}: {} problem(s)", bad.display(), expected.len())),
        "{out}"
    );
    // Defaults standing in for the unreadable keys raise nothing of their own.
    assert!(!out.contains("robot.max_linear_velocity: 0.3"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `convoi check-config ARGS` with the environment changed by `env`: exit code and stdout.
fn check_with(
    args: &[&str],
    file: &std::path::Path,
    env: &[(&str, Option<&str>)],
) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_convoi"));
    cmd.arg("check-config").args(args).arg(file);
    cmd.env_remove("OPENAI_API_KEY")
        .env_remove("CREDENTIALS_DIRECTORY");
    for (k, v) in env {
        match v {
            Some(v) => cmd.env(k, v),
            None => cmd.env_remove(k),
        };
    }
    let out = cmd.output().expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn the_mode_is_named_and_strict_fails_on_a_file_that_can_only_run_plain_dwa() {
    let dir = std::env::temp_dir().join(format!("convoi-check-mode-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // The shipped file names no CLIP model: plain DWA, and --strict says no.
    let plain = shipped_turtlebot(&dir.join("plain"), |t| t);
    let (code, out) = check_with(&[], &plain, &[("OPENAI_API_KEY", Some("sk-test"))]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains(": ok, runs as plain DWA\n"), "{out}");
    assert!(
        out.contains("\n  no [clip] model is configured (CoNVOI needs CLIP for the context)\n"),
        "{out}"
    );
    assert!(out.contains("\n  VLM: openai gpt-4o\n"), "{out}");
    let (code, out) = check_with(
        &["--strict"],
        &plain,
        &[("OPENAI_API_KEY", Some("sk-test"))],
    );
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("  --strict: it can only run as plain DWA"),
        "{out}"
    );
    let blind = shipped_turtlebot(&dir.join("blind"), |t| {
        t.replace(
            "\nimage_transport = \"raw\"",
            "\nimage_transport = \"none\"",
        )
    });
    let (code, out) = check_with(&["--strict"], &blind, &[]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("\n  ros.image_transport = \"none\": no camera\n"),
        "{out}"
    );

    // With CLIP that loads, a camera and a provider: CoNVOI.
    let (Some(models), Some(ort)) = (clip_test_models(), test_env_path("ORT_DYLIB_PATH")) else {
        return;
    };
    let clip = |tag: &str, vision: PathBuf| {
        shipped_turtlebot(&dir.join(tag), |t| {
            in_section(
                &t,
                "clip",
                &format!(
                    "vision_model = {:?}\ntext_model = {:?}\n",
                    vision.display().to_string(),
                    models.join("text.onnx").display().to_string()
                ),
            )
        })
    };
    let convoi = clip("convoi", models.join("vision.onnx"));
    let ort = ort.display().to_string();
    let (code, out) = check_with(
        &["--strict"],
        &convoi,
        &[
            ("OPENAI_API_KEY", Some("sk-test")),
            ("ORT_DYLIB_PATH", Some(&ort)),
        ],
    );
    assert_eq!(code, 0, "{out}");
    assert!(out.contains(": ok, runs CoNVOI\n"), "{out}");
    assert!(out.contains("\n  camera: camera/image_raw\n"), "{out}");
    assert!(out.contains("\n  context detection: CLIP ("), "{out}");
    // Only the key missing here: the service may have it as a credential.
    let (code, out) = check_with(&["--strict"], &convoi, &[("ORT_DYLIB_PATH", Some(&ort))]);
    assert_eq!(code, 0, "{out}");
    assert!(
        out.contains(": ok, runs CoNVOI once the VLM's key is found, plain DWA without it\n"),
        "{out}"
    );
    assert!(
        out.contains("\n  VLM: openai gpt-4o; its key is not found here (the VLM cannot be used: vlm.provider[0]: no API key found: "),
        "{out}"
    );
    // A model file that is not there: the daemon would run plain DWA.
    let missing = clip("missing", dir.join("no-such-model.onnx"));
    let (code, out) = check_with(
        &["--strict"],
        &missing,
        &[
            ("OPENAI_API_KEY", Some("sk-test")),
            ("ORT_DYLIB_PATH", Some(&ort)),
        ],
    );
    assert_eq!(code, 1, "{out}");
    assert!(out.contains(": ok, runs as plain DWA\n"), "{out}");
    assert!(out.contains("\n  [clip] cannot be used: "), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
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
        out.contains("cannot read config file /nonexistent/convoi.toml"),
        "{out}"
    );
}

/// `convoi ARGS`: exit code and stderr + stdout.
fn convoi(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .output()
        .expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

#[test]
fn files_without_end_are_refused_at_a_named_limit() {
    // Each of these read /dev/zero until the machine ran out of memory.
    let (code, out) = check(&[PathBuf::from("/dev/zero")]);
    assert_ne!(code, 0);
    assert!(
        out.contains("/dev/zero is larger than 1048576 bytes, the limit for a config file"),
        "{out}"
    );

    let dir = std::env::temp_dir().join(format!("convoi-dev-zero-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("robot.toml");
    let shipped = std::fs::read_to_string(repo().join("config/turtlebot2.toml")).unwrap();
    assert!(shipped.contains("catalogue = \"contexts/default.toml\""));
    std::fs::write(
        &config,
        shipped.replace(
            "catalogue = \"contexts/default.toml\"",
            "catalogue = \"/dev/zero\"",
        ),
    )
    .unwrap();
    let (code, out) = check(std::slice::from_ref(&config));
    assert_ne!(code, 0);
    assert!(out.contains("the limit for a context catalogue"), "{out}");
    let (code, out) = convoi(&[
        "demo",
        "--config",
        config.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(out.contains("the limit for a context catalogue"), "{out}");

    let csv = dir.join("path.csv");
    std::fs::write(&csv, "x,y\n0,0\n1,0\n").unwrap();
    let (code, out) = convoi(&[
        "compare-paths",
        "--reference",
        "/dev/zero",
        "--candidate",
        csv.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(out.contains("path CSV /dev/zero is larger than"), "{out}");

    let turtlebot = repo().join("config/turtlebot2.toml");
    let png = dir.join("frame.png");
    image::RgbImage::new(64, 36).save(&png).unwrap();
    let (code, out) = convoi(&[
        "mark",
        "--config",
        turtlebot.to_str().unwrap(),
        "--image",
        png.to_str().unwrap(),
        "--scan",
        "/dev/zero",
        "--out",
        dir.join("m.png").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        out.contains("scan JSON /dev/zero is larger than 16777216 bytes"),
        "{out}"
    );

    let (code, out) = convoi(&[
        "demo",
        "--scenario",
        "/dev/zero",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(out.contains("the limit for a scenario file"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn flag_values_out_of_range_are_refused_by_name() {
    // --latency nan became 0, --timeout 1e9 ran for ever, --seeds 0 wrote
    // empty tables, and -1 was taken for a flag.
    for (args, says) in [
        (&["demo", "--latency", "nan"][..], "allowed 0 to 120 s"),
        (&["demo", "--timeout", "1e9"][..], "allowed 0 to 3600 s"),
        (&["eval", "--seeds", "0"][..], "allowed 1 to 1000 seeds"),
        // A negative number is a value, not a flag.
        (&["eval", "--latency", "-1"][..], "allowed 0 to 120 s"),
        (&["demo", "--timeout", "-5"][..], "allowed 0 to 3600 s"),
    ] {
        let (code, out) = convoi(args);
        assert_eq!(code, 2, "{args:?}: {out}");
        assert!(out.contains(says), "{args:?}: {out}");
    }
}

#[test]
fn scenario_files_are_checked_as_scenarios() {
    // Each printed ten "unknown section" lines: it was read as a platform file.
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("config/scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 11, "{files:?}");
    let (code, out) = check(&files);
    assert_eq!(code, 0, "{out}");
    assert!(!out.contains("unknown section"), "{out}");
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy();
        let line = format!("{}: ok (scenario file: {name}, ", f.display());
        assert!(out.contains(&line), "no {line:?} in:\n{out}");
    }

    // A broken scenario gets the simulator's problems, each naming its key.
    let dir = std::env::temp_dir().join(format!("convoi-check-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad_scenario.toml");
    let shipped =
        std::fs::read_to_string(repo().join("config/scenarios/corridor_right.toml")).unwrap();
    assert!(shipped.contains("goal = { x = 20.0, y = 0.0 }"));
    std::fs::write(
        &bad,
        shipped.replace(
            "goal = { x = 20.0, y = 0.0 }",
            "goal = { x = 20.0, y = 0.0, z = 1.0 }",
        ),
    )
    .unwrap();
    let (code, out) = check(std::slice::from_ref(&bad));
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains(&format!("{} (scenario file): 1 problem(s)", bad.display())),
        "{out}"
    );
    assert!(out.contains("goal.z"), "{out}");
    assert!(!out.contains("unknown section"), "{out}");

    // A file that is no kind at all says what was expected.
    let odd = dir.join("odd.toml");
    std::fs::write(&odd, "[robto]\nradius = 0.2\n").unwrap();
    let (code, out) = check(std::slice::from_ref(&odd));
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("robto: unknown section"), "{out}");
    assert!(
        out.contains("read as a platform file, whose sections are platform, robot"),
        "{out}"
    );
    assert!(out.contains("a scenario file family, start, goal"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}
