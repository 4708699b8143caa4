//! README.md against the binary: the check-config session it shows is run
//! and its output compared line for line; every command of `convoi --help`
//! is in its table, and each command's help line names its subcommands.
//! (The `convoi sim serve` result line's shape is checked by
//! `run_sim_serve.rs`, which runs that pair; `readme_install.rs` follows the
//! install block.)

mod common;

use common::readme::{readme, sessions_starting, write_shown};
use std::path::Path;
use std::process::Command;

/// `convoi ARGS` in `dir` without any VLM key in reach: stdout and the exit code.
fn convoi_in(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .current_dir(dir)
        .env_remove("OPENAI_API_KEY")
        .env_remove("GEMINI_API_KEY")
        .env_remove("CREDENTIALS_DIRECTORY")
        .output()
        .expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn the_check_config_session_prints_what_the_readme_shows() {
    let sessions = sessions_starting("convoi check-config");
    assert_eq!(sessions.len(), 1, "one check-config session in README.md");
    let dir = std::env::temp_dir().join(format!("convoi-readme-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The shown paths are the repository's: config/ as in a checkout.
    std::os::unix::fs::symlink(common::repo().join("config"), dir.join("config")).unwrap();
    let mut ran = 0;
    for (cmd, shown) in &sessions[0] {
        let words: Vec<&str> = cmd.split_whitespace().collect();
        match words.as_slice() {
            ["cat", file] => write_shown(&dir, file, shown),
            ["convoi", args @ ..] => {
                let (code, out) = convoi_in(&dir, args);
                let got: Vec<&str> = out.lines().collect();
                assert_eq!(
                    got,
                    shown.iter().map(String::as_str).collect::<Vec<_>>(),
                    "`{cmd}` (exit {code}) prints, against README.md:\n{out}"
                );
                ran += 1;
            }
            _ => panic!("README.md's check-config session has `{cmd}`, which this test cannot run"),
        }
    }
    assert!(ran >= 2, "{ran} commands run");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The subcommands `convoi [PARENT] --help` lists, with their help lines.
fn subcommands(parent: &[&str]) -> Vec<(String, String)> {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(parent)
        .arg("--help")
        .output()
        .expect("run convoi --help");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    // A command without subcommands has no "Commands:" list.
    let Some(commands) = text.split("Commands:\n").nth(1) else {
        return Vec::new();
    };
    commands
        .lines()
        .take_while(|l| !l.is_empty())
        .filter_map(|l| {
            let l = l.trim_start();
            let (name, about) = l.split_once(' ')?;
            (name != "help").then(|| (name.to_string(), about.trim().to_string()))
        })
        .collect()
}

#[test]
fn every_command_is_in_the_readme_and_each_help_line_names_its_subcommands() {
    let about = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .arg("--help")
        .output()
        .expect("run convoi --help");
    let about = String::from_utf8_lossy(&about.stdout).into_owned();
    assert!(!about.contains("(later)"), "{about}");
    let readme = readme();
    let table = readme
        .lines()
        .find(|l| l.starts_with("| `convoi-daemon/` |"))
        .expect("README.md's convoi-daemon row");
    let commands = subcommands(&[]);
    assert!(commands.len() >= 10, "{commands:?}");
    for (name, line) in commands {
        assert!(
            table.contains(&format!("`{name}")),
            "`convoi {name}` is missing from README.md's convoi-daemon row"
        );
        let subs = subcommands(&[name.as_str()]);
        let own = Command::new(env!("CARGO_BIN_EXE_convoi"))
            .args([name.as_str(), "--help"])
            .output()
            .expect("run convoi CMD --help");
        let own = String::from_utf8_lossy(&own.stdout).into_owned();
        let own_first = own.lines().next().unwrap_or_default().to_string();
        for (sub, _) in subs {
            for (what, text) in [("convoi --help", &line), ("its own --help", &own_first)] {
                assert!(
                    text.contains(&sub),
                    "`convoi {name}`'s line in {what} does not name `{sub}`: {text}"
                );
            }
            // A shown session of a subcommand keeps to the table too.
            assert!(
                readme.contains(&format!("convoi {name} {sub}")),
                "README.md never shows `convoi {name} {sub}`"
            );
        }
    }
}

#[test]
fn the_python_reading_shown_reads_ros_messages_and_decisions() {
    let blocks: Vec<Vec<String>> = common::readme::fenced_blocks(&readme())
        .into_iter()
        .filter(|(lang, _)| lang == "python")
        .map(|(_, lines)| lines)
        .collect();
    assert_eq!(blocks.len(), 1, "one python block in README.md");
    let code = blocks[0].join("\n");
    let shown = "convoi-demo/run.mcap";
    assert!(code.contains(shown), "{code}");
    let dir = std::env::temp_dir().join(format!("convoi-readme-python-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let demo = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["demo", "--annotator", "--out"])
        .arg(dir.join("convoi-demo"))
        .output()
        .expect("run convoi demo");
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    // README.md's "N of N twists identical" is this run replayed.
    let shown_twists = readme()
        .split(" twists identical bit for bit with the")
        .next()
        .and_then(|before| before.rsplit("with its ").next())
        .and_then(|n| n.split_once(" of "))
        .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
        .expect("README.md's \"with its N of N twists identical\"");
    let replay = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .arg("replay")
        .arg(dir.join(shown))
        .arg("--config")
        .arg(common::repo().join("config/turtlebot2.toml"))
        .arg("--json")
        .output()
        .expect("run convoi replay");
    let summary: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap_or_else(|e| {
        panic!(
            "replay summary ({e}): {}",
            String::from_utf8_lossy(&replay.stderr)
        )
    });
    assert_eq!(
        (
            summary["identical"].to_string(),
            summary["compared"].to_string()
        ),
        shown_twists,
        "README.md's twists against this replay: {summary}"
    );
    let (python, _) = common::bag::bag_python();
    let out = Command::new(python)
        .args(["-c", &code])
        .current_dir(&dir)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let count = |prefix: &str| stdout.lines().filter(|l| l.starts_with(prefix)).count();
    assert!(
        count("/cmd_vel Twist(") > 100,
        "{}",
        &stdout[..stdout.len().min(2000)]
    );
    // The decisions, decoded as JSON (dicts): contexts and queries.
    let head: String = stdout.chars().take(2000).collect();
    assert!(count("/convoi/decisions {") >= 3, "{head}");
    for kind in ["context", "query"] {
        assert!(
            count(&format!("/convoi/decisions {{'kind': '{kind}'")) >= 1,
            "no {kind} decision: {head}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
