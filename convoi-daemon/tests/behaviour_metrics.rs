//! `convoi eval` reports the behaviour metrics and the behaved verdict: the
//! headline table, per-run columns in eval.csv and keys in eval.json, and
//! every table says what it shows (here, with the annotator: pipeline
//! fidelity). docs/eval.md, "Behaviour metrics and the behaved verdict".

use std::process::Command;

#[test]
fn eval_reports_behaviour_and_says_what_its_tables_show() {
    let out = std::env::temp_dir().join(format!("convoi-eval-behaviour-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args([
            "eval",
            "--scenarios",
            "people_group",
            "crosswalk",
            "--methods",
            "dwa",
            "--no-record",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run convoi eval");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let md = std::fs::read_to_string(out.join("eval.md")).expect("eval.md");
    // The behaviour table comes first, and every table names what it shows.
    let headings: Vec<&str> = md.lines().filter(|l| l.starts_with("### ")).collect();
    assert_eq!(headings.len(), 3, "{md}");
    assert!(headings[0].starts_with("### Behaviour"), "{md}");
    for h in &headings {
        assert!(h.ends_with("— pipeline fidelity (annotator)"), "{h}");
    }
    let header = md
        .lines()
        .find(|l| l.starts_with("| scenario | method | behaved |"))
        .expect("the behaviour table");
    let columns: Vec<&str> = header.split('|').map(str::trim).collect();
    let at = |name: &str| {
        columns
            .iter()
            .position(|c| c.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} column in {header}"))
    };
    let cells = |scenario: &str| -> Vec<String> {
        md.lines()
            .find(|l| l.starts_with(&format!("| {scenario} | dwa |")))
            .unwrap_or_else(|| panic!("no {scenario} row in {md}"))
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    // The crosswalk column is filled for the crosswalk family only.
    assert_eq!(
        cells("people_group")[at("crossed on crosswalk")],
        "–",
        "{md}"
    );
    let crosswalk = cells("crosswalk")[at("crossed on crosswalk")].clone();
    assert!(crosswalk == "0/1" || crosswalk == "1/1", "{md}");
    // A person stands in people_group: a closest approach is reported.
    assert_ne!(cells("people_group")[at("closest person")], "–", "{md}");

    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).expect("eval.json"))
            .expect("eval.json is JSON");
    for r in rows.as_array().expect("rows") {
        for key in [
            "trajectory_length",
            "preferred_share",
            "forbidden_time",
            "forbidden_distance",
            "plain_road_distance",
            "crossed_on_crosswalk",
            "group_passes",
            "closest_person",
            "behaved",
            "broken_rules",
            "behaviour_failures",
        ] {
            assert!(r.get(key).is_some(), "no {key} in {r}");
        }
        // The verdict and its reasons agree.
        let behaved = r["behaved"].as_bool().expect("behaved");
        let failures = r["behaviour_failures"].as_array().expect("failures");
        assert_eq!(behaved, failures.is_empty(), "{r}");
        assert_eq!(
            failures.len(),
            r["broken_rules"].as_array().map_or(0, Vec::len),
            "{r}"
        );
        if r["reached_goal"] == false {
            assert!(!behaved, "{r}");
        }
    }
    let crosswalk = rows
        .as_array()
        .and_then(|a| a.iter().find(|r| r["scenario"] == "crosswalk"))
        .expect("the crosswalk run");
    assert!(crosswalk["plain_road_distance"].is_number(), "{crosswalk}");
    let people = rows
        .as_array()
        .and_then(|a| a.iter().find(|r| r["scenario"] == "people_group"))
        .expect("the people_group run");
    assert!(people["plain_road_distance"].is_null(), "{people}");

    let csv = std::fs::read_to_string(out.join("eval.csv")).expect("eval.csv");
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    for line in lines {
        assert_eq!(line.split(',').count(), head.len(), "{line}");
    }
    assert!(head.ends_with(&[
        "preferred_share",
        "forbidden_distance",
        "forbidden_time",
        "plain_road_distance",
        "crossed_on_crosswalk",
        "group_passes",
        "closest_person",
        "behaved",
        "broken_rules",
    ]));
    let runs_md = std::fs::read_to_string(out.join("runs.md")).expect("runs.md");
    assert!(
        runs_md.contains("### Behaviour — pipeline fidelity (annotator)"),
        "{runs_md}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
