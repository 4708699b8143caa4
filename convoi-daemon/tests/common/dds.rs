//! `convoi run` against the independent ROS 2 peer: `tests/dds/peer.py` on
//! Eclipse Cyclone DDS (Python), both on loopback only. Every child is a
//! [`Reaped`]: killed when the test ends, however it ends; every wait is
//! bounded.
//!
//! The peer's interpreter and folder come from `CONVOI_DDS_PYTHON` and
//! `CONVOI_DDS_PEER_DIR` (`scripts/dds-test-env.sh`, which scripts/test-all
//! sources); without them a test fails, saying so.

use super::shipped_turtlebot;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Where the Cyclone peer lives.
pub struct PeerEnv {
    /// The venv's python with cyclonedds.
    pub python: PathBuf,
    /// tests/dds: peer.py, cyclone-lo.xml.
    pub dir: PathBuf,
}

impl PeerEnv {
    /// From the environment; panics (the test fails) without it.
    pub fn get() -> Self {
        let var = |name: &str| match std::env::var_os(name) {
            Some(v) if !v.is_empty() => PathBuf::from(v),
            _ => panic!(
                "{name} is not set: run scripts/test-all, or `source scripts/dds-test-env.sh` in the \
                 repository root before `cargo test` (it installs Cyclone DDS for Python into .venv/ \
                 and exports CONVOI_DDS_PYTHON and CONVOI_DDS_PEER_DIR)"
            ),
        };
        let env = Self {
            python: var("CONVOI_DDS_PYTHON"),
            dir: var("CONVOI_DDS_PEER_DIR"),
        };
        assert!(
            env.python.exists(),
            "CONVOI_DDS_PYTHON = {} does not exist",
            env.python.display()
        );
        assert!(
            env.dir.join("peer.py").exists(),
            "CONVOI_DDS_PEER_DIR = {} has no peer.py",
            env.dir.display()
        );
        env
    }

    /// `CYCLONEDDS_URI` of every Cyclone process: the loopback-only config.
    pub fn cyclone_uri(&self) -> String {
        format!("file://{}", self.dir.join("cyclone-lo.xml").display())
    }
}

/// The DDS domain of test `index` (0..20) of a test file: 150 and up (below
/// 150 is `run_sim_serve`'s), a block of 20 chosen by the pid so that two
/// runs of the same file at once rarely meet. Always ≤ 229.
pub fn domain(index: u16) -> u16 {
    assert!(index < 20, "domain index {index} is not below 20");
    150 + (std::process::id() % 4) as u16 * 20 + index
}

/// A fresh, empty temp dir for test `name`.
pub fn test_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-dds-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test dir");
    dir
}

/// A child process that is killed (SIGKILL) and waited for when dropped.
pub struct Reaped {
    /// What it is, for messages.
    pub name: String,
    /// The process.
    pub child: Child,
    /// Its stderr (and stdout), for messages.
    pub log: PathBuf,
}

impl Reaped {
    /// Waits at most `limit` for the process to exit.
    pub fn wait_for(&mut self, limit: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + limit;
        loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Whether it still runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM, then at most `limit` for the exit (SIGKILL after that, in
    /// `Drop`). `None`: it did not exit in time.
    pub fn terminate(&mut self, limit: Duration) -> Option<ExitStatus> {
        if let Ok(Some(s)) = self.child.try_wait() {
            return Some(s);
        }
        // SAFETY: kill(2) on our own child's pid, which has not been reaped yet.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM);
        }
        self.wait_for(limit)
    }

    /// The log so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The last `n` lines of the log that are not RustDDS's own, with the
    /// log's path: for failure messages.
    pub fn log_tail(&self, n: usize) -> String {
        let text = self.log_text();
        let lines: Vec<&str> = text.lines().filter(|l| !l.contains("rustdds::")).collect();
        let start = lines.len().saturating_sub(n);
        format!(
            "--- {} ({}, last {} lines without rustdds) ---\n{}\n",
            self.name,
            self.log.display(),
            lines.len() - start,
            lines[start..].join("\n")
        )
    }
}

impl Drop for Reaped {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// Starts `cmd` with stdout and stderr into `log`.
fn spawn_logged(name: &str, mut cmd: Command, log: PathBuf) -> Reaped {
    let file = File::create(&log).expect("create the log file");
    cmd.stdin(Stdio::null())
        .stdout(file.try_clone().expect("log file"))
        .stderr(file);
    let child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
    Reaped {
        name: name.to_string(),
        child,
        log,
    }
}

/// `text` (TOML) with `key = value` in `[section]`: the key's line replaced
/// when the section has it, else added under the header; the section added
/// at the end when there is none.
pub fn set_key(text: &str, section: &str, key: &str, value: &str) -> String {
    let header = format!("[{section}]");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let line = format!("{key} = {value}");
    match lines.iter().position(|l| l.trim() == header) {
        Some(start) => {
            let end = lines[start + 1..]
                .iter()
                .position(|l| l.trim_start().starts_with('['))
                .map_or(lines.len(), |i| start + 1 + i);
            let is_key = |l: &String| {
                l.split_once('=')
                    .is_some_and(|(k, _)| k.trim() == key && !l.trim_start().starts_with('#'))
            };
            match lines[start + 1..end].iter().position(is_key) {
                Some(i) => lines[start + 1 + i] = line,
                None => lines.insert(start + 1, line),
            }
        }
        None => {
            lines.push(String::new());
            lines.push(header);
            lines.push(line);
        }
    }
    lines.join("\n") + "\n"
}

/// Sets `key = value` in `[section]` of the config file at `path`
/// (see [`set_key`]).
pub fn set_config_key(path: &Path, section: &str, key: &str, value: &str) {
    let text = std::fs::read_to_string(path).expect("read the config");
    std::fs::write(path, set_key(&text, section, key, value)).expect("write the config");
}

/// `text` with its `[vlm]` section (and its `[[vlm.provider]]` tables)
/// replaced by `section`.
fn replace_vlm(text: &str, section: &str) -> String {
    let start = text.find("\n[vlm]").expect("the shipped file has [vlm]") + 1;
    let end = text[start..]
        .match_indices("\n[")
        .map(|(i, _)| start + i + 1)
        .find(|&i| !text[i..].starts_with("[vlm") && !text[i..].starts_with("[[vlm"))
        .unwrap_or(text.len());
    format!("{}{section}\n{}", &text[..start], &text[end..])
}

/// The shipped TurtleBot 2 file for a DDS test, in `dir`: DDS pinned to
/// 127.0.0.1, `image_transport` as given, no memory lock (the test machine
/// is not the robot), and `[vlm]` replaced by `vlm` when given.
pub fn robot_config(dir: &Path, image_transport: &str, vlm: Option<&str>) -> PathBuf {
    let vlm = vlm.map(str::to_string);
    let transport = format!("{image_transport:?}");
    shipped_turtlebot(dir, |text| {
        let text = match vlm {
            Some(section) => replace_vlm(&text, &section),
            None => text,
        };
        let text = set_key(&text, "ros", "interfaces", "[\"127.0.0.1\"]");
        let text = set_key(&text, "ros", "image_transport", &transport);
        set_key(&text, "realtime", "lock_memory", "false")
    })
}

/// The environment variables of real VLM keys, removed from every convoi
/// run (a test must never reach a real provider).
const REAL_KEYS: &[&str] = &["OPENAI_API_KEY", "GEMINI_API_KEY", "CREDENTIALS_DIRECTORY"];

/// `convoi run --config CONFIG` on `domain` with `envs`, logging to
/// `dir/convoi.log`; waits (at most 30 s) until it has subscribed and
/// advertised its topics.
pub fn start_convoi(dir: &Path, config: &Path, domain: u16, envs: &[(&str, &str)]) -> Reaped {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_convoi"));
    cmd.args(["run", "--exit-after", "300", "--stats-out"])
        .arg(dir.join("convoi-stats.json"))
        .arg("--config")
        .arg(config)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RUST_LOG", "info,rustdds=warn")
        .env("NO_COLOR", "1")
        .env_remove("NOTIFY_SOCKET")
        .env_remove("WATCHDOG_USEC")
        .env_remove("WATCHDOG_PID");
    for k in REAL_KEYS {
        cmd.env_remove(k);
    }
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let mut convoi = spawn_logged("convoi run", cmd, dir.join("convoi.log"));
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let log = convoi.log_text();
        if log.contains("activated: subscribed") {
            // The network rule: DDS on loopback only.
            assert!(
                log.contains("interfaces=[127.0.0.1]"),
                "convoi's DDS is not pinned to 127.0.0.1\n{}",
                convoi.log_tail(40)
            );
            return convoi;
        }
        if !convoi.running() {
            panic!(
                "convoi run exited before it was activated\n{}",
                convoi.log_tail(40)
            );
        }
        if Instant::now() > deadline {
            panic!(
                "convoi run was not activated within 30 s\n{}",
                convoi.log_tail(40)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `peer.py --domain DOMAIN --duration DURATION --report dir/peer.json ARGS`,
/// logging to `dir/peer.log`.
pub fn start_peer(
    env: &PeerEnv,
    dir: &Path,
    domain: u16,
    duration_s: f64,
    args: &[&str],
) -> Reaped {
    let mut cmd = Command::new(&env.python);
    cmd.arg(env.dir.join("peer.py"))
        .args([
            "--domain",
            &domain.to_string(),
            "--duration",
            &duration_s.to_string(),
        ])
        .arg("--report")
        .arg(dir.join("peer.json"))
        .args(args)
        .env("CYCLONEDDS_URI", env.cyclone_uri())
        .env("ROS_DOMAIN_ID", domain.to_string());
    spawn_logged("peer.py", cmd, dir.join("peer.log"))
}

/// What a run gave: the peer's report and both logs (for messages).
pub struct Outcome {
    /// peer.py's JSON report.
    pub report: serde_json::Value,
    /// peer.py's exit status.
    pub peer_status: ExitStatus,
    /// convoi's exit status after SIGTERM.
    pub convoi_status: Option<ExitStatus>,
    /// The tails of both logs.
    pub logs: String,
    /// convoi's whole log.
    pub convoi_log: String,
}

impl Outcome {
    /// The report and logs, for a failure message.
    pub fn context(&self) -> String {
        let mut report = self.report.clone();
        // The twist log is long; its head and tail are enough.
        if let Some(t) = report.get_mut("twists").and_then(|t| t.as_array_mut())
            && t.len() > 20
        {
            let n = t.len();
            let tail = t.split_off(n - 10);
            t.truncate(10);
            t.push(serde_json::json!(format!("... {} more ...", n - 20)));
            t.extend(tail);
        }
        format!(
            "peer report:\n{}\n{}",
            serde_json::to_string_pretty(&report).unwrap_or_default(),
            self.logs
        )
    }
}

/// Waits for the peer to end (its `--duration` plus `slack`), then stops
/// convoi with SIGTERM (10 s at most) and reads the report.
pub fn finish(mut peer: Reaped, mut convoi: Reaped, dir: &Path, limit: Duration) -> Outcome {
    let peer_status = peer.wait_for(limit);
    let convoi_status = convoi.terminate(Duration::from_secs(10));
    let logs = format!("{}{}", peer.log_tail(15), convoi.log_tail(30));
    let Some(peer_status) = peer_status else {
        panic!("peer.py did not end within {limit:?}\n{logs}");
    };
    let text = std::fs::read_to_string(dir.join("peer.json"))
        .unwrap_or_else(|e| panic!("no peer report ({e}); peer exit {peer_status}\n{logs}"));
    let report =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("peer report: {e}\n{text}\n{logs}"));
    Outcome {
        report,
        peer_status,
        convoi_status,
        logs,
        convoi_log: convoi.log_text(),
    }
}

/// A `[vlm]` section with one OpenAI-compatible provider at `url` (a test
/// server on 127.0.0.1) whose key is in `$key_var`; no retries, no pacing.
pub fn vlm_section(url: &str, key_var: &str) -> String {
    format!(
        "[vlm]\ntimeout_s = 5.0\nmin_interval_s = 0.0\nmax_retries = 0\n\n[[vlm.provider]]\n\
         name = \"local test\"\nbase_url = \"{url}/v1\"\nmodel = \"gpt-4o\"\napi_key_env = \"{key_var}\"\n"
    )
}

/// Points `config`'s `[clip]` at the tiny generated CLIP models on ONNX
/// Runtime (a stand-in for ViT-B/32, which cannot be downloaded here); fails
/// without scripts/test-all's set-up.
pub fn use_clip_test_models(config: &Path) {
    let models = std::env::var("CONVOI_CLIP_TEST_MODELS")
        .expect("CONVOI_CLIP_TEST_MODELS is not set: run scripts/test-all");
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some(),
        "ORT_DYLIB_PATH is not set: run scripts/test-all"
    );
    for (key, file) in [("vision_model", "vision.onnx"), ("text_model", "text.onnx")] {
        set_config_key(
            config,
            "clip",
            key,
            &format!("{:?}", format!("{models}/{file}")),
        );
    }
}

/// `intruder.py --domain DOMAIN --report dir/intruder.json ARGS` (a second
/// publisher on the robot's topics), logging to `dir/intruder.log`.
pub fn start_intruder(env: &PeerEnv, dir: &Path, domain: u16, args: &[&str]) -> Reaped {
    let mut cmd = Command::new(&env.python);
    cmd.arg(env.dir.join("intruder.py"))
        .args(["--domain", &domain.to_string()])
        .arg("--report")
        .arg(dir.join("intruder.json"))
        .args(args)
        .env("CYCLONEDDS_URI", env.cyclone_uri())
        .env("ROS_DOMAIN_ID", domain.to_string());
    spawn_logged("intruder.py", cmd, dir.join("intruder.log"))
}

/// The peer report's `twists`: (t, v, w) as the peer received them.
pub fn report_twists(report: &serde_json::Value) -> Vec<(f64, f64, f64)> {
    report["twists"]
        .as_array()
        .expect("twists")
        .iter()
        .map(|t| {
            (
                t[0].as_f64().unwrap(),
                t[1].as_f64().unwrap(),
                t[2].as_f64().unwrap(),
            )
        })
        .collect()
}
