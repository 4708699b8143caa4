//! What `convoi demo` reports about its queries: a run where every VLM
//! query failed says so (it reported "queries 27" and nothing else), and
//! decisions.jsonl writes its times to the microsecond (not `4.99999999999999`).

use std::process::Command;

/// The decimals of every number after `"key":` in `line`.
fn decimals_after(line: &str, key: &str) -> Vec<usize> {
    let pattern = format!("\"{key}\":");
    line.match_indices(&pattern)
        .map(|(i, _)| {
            let number: String = line[i + pattern.len()..]
                .chars()
                .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | 'e' | 'E' | '+'))
                .collect();
            number.split_once('.').map_or(0, |(_, frac)| {
                frac.chars().take_while(char::is_ascii_digit).count()
            })
        })
        .collect()
}

#[test]
fn a_run_whose_queries_all_failed_says_so() {
    let out = std::env::temp_dir().join(format!("convoi-demo-failed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args([
            "demo",
            "--annotator",
            "--scenario",
            "corridor_right",
            "--timeout",
            "10",
            "--fault",
            "vlm_5xx@0",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run convoi demo");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );

    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json"),
    )
    .expect("metrics.json is JSON");
    let convoi = &metrics[0];
    assert_eq!(convoi["method"], "convoi", "{metrics}");
    let queries = convoi["queries"].as_u64().expect("queries");
    assert!(queries >= 2, "{metrics}");
    assert_eq!(convoi["answered_queries"].as_u64(), Some(0), "{metrics}");
    // Each failed, but for the last one, which may still be waiting at the end.
    let failed = convoi["failed_queries"].as_u64().expect("failed_queries");
    assert!(failed <= queries && failed + 1 >= queries, "{metrics}");
    assert_eq!(metrics[1]["failed_queries"].as_u64(), Some(0), "{metrics}");

    // The table and the summary line say it too.
    let header = stdout
        .lines()
        .find(|l| l.starts_with("| scenario |"))
        .expect("the metrics table");
    let columns: Vec<&str> = header.split('|').map(str::trim).collect();
    let at = |name: &str| {
        columns
            .iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("no {name} column in {header}"))
    };
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| corridor_right | convoi |"))
        .expect("convoi's row");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert_eq!(cells[at("queries")], queries.to_string(), "{row}");
    assert_eq!(cells[at("failed")], failed.to_string(), "{row}");
    let waiting = queries - failed;
    assert!(
        stdout.contains(&format!(
            "of the {queries} queries (0 answered, {failed} failed, 0 rejected by the answer check and asked again, {waiting} still waiting at the end)"
        )),
        "{stdout}"
    );

    // Every time in decisions.jsonl is written to the microsecond at most.
    let decisions = std::fs::read_to_string(out.join("decisions.jsonl")).expect("decisions.jsonl");
    let failures = decisions
        .lines()
        .filter(|l| l.contains(r#""kind":"failure""#))
        .count();
    assert!(failures as u64 >= failed, "{decisions}");
    for line in decisions.lines() {
        for key in ["t", "latency"] {
            for d in decimals_after(line, key) {
                assert!(d <= 6, "{key} with {d} decimals: {line}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
