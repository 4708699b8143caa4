//! `convoi compare-paths` on hand-made CSV files.

use std::process::Command;

fn run(files: &[(&str, &str)], extra: &[&str]) -> (i32, String, String) {
    let dir = std::env::temp_dir().join(format!(
        "convoi-cmp-{}-{}",
        std::process::id(),
        files[0].1.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let mut args = vec!["compare-paths".to_string()];
    for (flag, body) in files {
        let p = dir.join(format!("{flag}.csv"));
        std::fs::write(&p, body).unwrap();
        args.push(format!("--{flag}"));
        args.push(p.display().to_string());
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(&args)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn frechet_and_lengths_as_json() {
    let (code, out, err) = run(
        &[
            ("reference", "x,y\n0,0\n1,0\n2,0\n"),
            ("candidate", "x, y\n0,1\n1,1\n2,1\n3,1\n"),
        ],
        &["--json"],
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(
        (v["frechet"].as_f64().unwrap() - 2f64.sqrt()).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(v["reference_length"].as_f64(), Some(2.0));
    assert_eq!(v["candidate_length"].as_f64(), Some(3.0));
    // 3 m over the straight line from (0, 1) to the reference's end (2, 0).
    assert!((v["normalized_length"].as_f64().unwrap() - 3.0 / 5f64.sqrt()).abs() < 1e-9);
    assert_eq!(v["reference_normalized_length"].as_f64(), Some(1.0));
}

#[test]
fn bad_csv_names_the_file_line_and_value() {
    let (code, _, err) = run(
        &[
            ("reference", "x,y\n0,0\n1,zero\n"),
            ("candidate", "x,y\n0,0\n"),
        ],
        &[],
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("reference.csv line 3") && err.contains("`zero`"),
        "{err}"
    );
    let (code, _, err) = run(
        &[("reference", "a,b\n0,0\n"), ("candidate", "x,y\n0,0\n")],
        &[],
    );
    assert_eq!(code, 1);
    assert!(err.contains("no `x` and `y` columns"), "{err}");
}
