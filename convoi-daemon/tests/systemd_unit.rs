//! The shipped unit file: `systemd-analyze verify` passes on it (in a
//! scratch root with a placeholder binary, so nothing is installed) and
//! `systemd-analyze security --offline=true` rates its exposure at most 2.0;
//! its restart rule spares the config-error exit code `convoi run` uses.

mod common;

use std::process::Command;

fn unit() -> std::path::PathBuf {
    common::repo().join("deploy/systemd/convoi.service")
}

fn analyze() -> Command {
    // scripts/test-all installs Debian's systemd package when it is missing.
    Command::new("systemd-analyze")
}

#[test]
fn verify_passes_in_a_scratch_root() {
    let root = std::env::temp_dir().join(format!("convoi-unit-root-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("usr/lib/systemd")).unwrap();
    std::fs::create_dir_all(root.join("usr/local/bin")).unwrap();
    std::fs::create_dir_all(root.join("etc/systemd/system")).unwrap();
    let copied = Command::new("cp")
        .args(["-a", "/usr/lib/systemd/system"])
        .arg(root.join("usr/lib/systemd/"))
        .status()
        .expect("cp");
    assert!(
        copied.success(),
        "systemd's own units are in /usr/lib/systemd/system"
    );
    let bin = root.join("usr/local/bin/convoi");
    std::fs::write(&bin, "").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::copy(unit(), root.join("etc/systemd/system/convoi.service")).unwrap();
    let out = analyze()
        .arg("verify")
        .arg(format!("--root={}", root.display()))
        .arg("convoi.service")
        .output()
        .expect("systemd-analyze is installed (scripts/test-all installs it)");
    let _ = std::fs::remove_dir_all(&root);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    assert!(text.trim().is_empty(), "systemd-analyze verify: {text}");
}

#[test]
fn exposure_is_low_and_a_config_error_is_not_restarted() {
    let out = analyze()
        .args(["security", "--offline=true"])
        .arg(unit())
        .output()
        .expect("systemd-analyze is installed (scripts/test-all installs it)");
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.contains("Overall exposure level"))
        .unwrap_or_else(|| panic!("no exposure line in {text}"));
    let score: f64 = line
        .split(':')
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no score in {line:?}"));
    assert!(score <= 2.0, "{line}");
    let unit = std::fs::read_to_string(unit()).unwrap();
    for line in [
        "Type=notify",
        "RestartPreventExitStatus=78",
        "Restart=on-failure",
        "WatchdogSec=",
        "LimitRTPRIO=",
        "LimitMEMLOCK=infinity",
        "RestrictRealtime=no",
        "NoNewPrivileges=yes",
        "ProtectSystem=strict",
        "LoadCredential=openai-api-key:",
        "CapabilityBoundingSet=\n",
    ] {
        assert!(unit.contains(line), "the unit lacks {line:?}");
    }
}
