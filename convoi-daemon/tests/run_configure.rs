//! `convoi run`'s configure step refuses, with exit 78 (EX_CONFIG, which the
//! unit does not restart into) and before DDS opens, what this host cannot
//! give it: a `ros.interfaces` address no interface has, a `[live]` port
//! that is taken, a recording directory that is not one; and a config with
//! one topic for two roles. `check-config` names the first two config
//! problems too. Nothing here opens DDS (each test asserts it), and the one
//! foreign address used is TEST-NET-1 (192.0.2.1, RFC 5737), to which
//! nothing is sent.

mod common;

use common::dds::set_config_key;
use common::loopback_config;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn test_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-configure-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("test dir");
    dir
}

/// `convoi run --config CONFIG ARGS` (bounded: it stops by itself after 2 s
/// should it get past configure).
fn run(config: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["run", "--exit-after", "2", "--config"])
        .arg(config)
        .args(args)
        .env("ROS_DOMAIN_ID", (20 + std::process::id() % 30).to_string())
        .env("NO_COLOR", "1")
        .env_remove("NOTIFY_SOCKET")
        .env_remove("OPENAI_API_KEY")
        .env_remove("GEMINI_API_KEY")
        .env_remove("CREDENTIALS_DIRECTORY")
        .output()
        .expect("run convoi run")
}

/// Exit 78, `want` in stderr, DDS never opened.
fn assert_configure_failure(out: &Output, want: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(78), "{stderr}");
    assert!(stderr.contains(want), "{want:?} not in:\n{stderr}");
    assert!(
        !stderr.contains("joined domain"),
        "DDS was opened:\n{stderr}"
    );
}

fn check_config(config: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .arg("check-config")
        .arg(config)
        .output()
        .expect("run check-config");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn an_interface_address_this_host_does_not_have_exits_78_naming_it() {
    let dir = test_dir("interfaces");
    let config = loopback_config(&dir);
    set_config_key(
        &config,
        "ros",
        "interfaces",
        "[\"127.0.0.1\", \"192.0.2.1\"]",
    );
    let want = "ros.interfaces[1]: 192.0.2.1 is not an address of this host (its interfaces have ";
    assert_configure_failure(&run(&config, &[]), want);
    let (code, out) = check_config(&config);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains(want), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_topic_for_two_roles_exits_78_and_fails_check_config() {
    let dir = test_dir("topics");
    let config = loopback_config(&dir);
    set_config_key(&config, "ros", "odom_topic", "\"scan\"");
    set_config_key(&config, "ros", "cmd_vel_topic", "\"scan\"");
    let want =
        "ros.cmd_vel_topic: \"/scan\" is also ros.scan_topic: each role needs a topic of its own";
    assert_configure_failure(&run(&config, &[]), want);
    let (code, out) = check_config(&config);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains(want) && out.contains("ros.odom_topic: \"/scan\" is also ros.scan_topic"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_live_port_that_is_taken_exits_78() {
    let dir = test_dir("live-port");
    let config = loopback_config(&dir);
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
    let addr = taken.local_addr().unwrap();
    set_config_key(&config, "live", "listen", &format!("\"{addr}\""));
    assert_configure_failure(&run(&config, &[]), &format!("[live] listen = {addr}"));
    drop(taken);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_record_directory_that_is_not_one_exits_78() {
    let dir = test_dir("record-dir");
    let config = loopback_config(&dir);
    let file = dir.join("not-a-directory");
    std::fs::write(&file, b"a file").unwrap();
    set_config_key(
        &config,
        "record",
        "directory",
        &format!("{:?}", file.display().to_string()),
    );
    assert_configure_failure(
        &run(&config, &[]),
        &format!(
            "record.directory = {:?}: is not a directory",
            file.display().to_string()
        ),
    );
    // --record (over the config's) under a file: it cannot be made.
    let under = file.join("recordings");
    let out = run(&config, &["--record", &under.display().to_string()]);
    assert_configure_failure(
        &out,
        &format!(
            "--record = {:?}: cannot create it: ",
            under.display().to_string()
        ),
    );
    let _ = std::fs::remove_dir_all(&dir);
}
