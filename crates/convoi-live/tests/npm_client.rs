//! convoi-live read by an independent client: the npm `@foxglove/ws-protocol`
//! 0.8.0 `FoxgloveClient` (tests/npm_client/client.cjs under Node), which
//! offers only the legacy subprotocol `foxglove.websocket.v1`, as Lichtblick
//! does. It connects on 127.0.0.1, is advertised a CDR channel, subscribes
//! and decodes one `Message Data` frame.
//!
//! `scripts/live-test-env.sh` installs the client (pinned) and sets
//! `CONVOI_LIVE_NODE` and `CONVOI_LIVE_NPM_CLIENT`; without them the test
//! fails saying so, unless `CONVOI_SKIP_MISSING_TEST_ENV=1` asks for a skip.

use std::io::{BufRead, BufReader, Read};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use convoi_live::LiveServer;
use std_string::{STRING_DEFINITION, STRING_TYPE, cdr_string};

mod std_string;

/// `$var`, or `None` (a skip, said on stderr) when it is missing and
/// `CONVOI_SKIP_MISSING_TEST_ENV=1`; missing otherwise: a failure naming
/// what to run.
fn required_env(var: &str) -> Option<String> {
    match std::env::var(var) {
        Ok(v) => Some(v),
        Err(_) if std::env::var_os("CONVOI_SKIP_MISSING_TEST_ENV").is_some_and(|v| v == "1") => {
            eprintln!("{var} is not set: skipped (CONVOI_SKIP_MISSING_TEST_ENV=1)");
            None
        }
        Err(_) => panic!(
            "{var} is not set: run ./scripts/test-all (it installs and sets what the tests need), \
             or source scripts/live-test-env.sh; CONVOI_SKIP_MISSING_TEST_ENV=1 skips instead"
        ),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn the_npm_foxglove_client_reads_a_cdr_message_over_the_legacy_subprotocol() {
    let (Some(node), Some(script)) = (
        required_env("CONVOI_LIVE_NODE"),
        required_env("CONVOI_LIVE_NPM_CLIENT"),
    ) else {
        return;
    };
    let server =
        LiveServer::start(SocketAddr::from(([127, 0, 0, 1], 0)), "convoi npm").expect("start");
    let cdr = cdr_string("hello npm");
    server.publish_cdr("/chatter", STRING_TYPE, STRING_DEFINITION, 1, &cdr);

    let mut child = Command::new(&node)
        .arg(&script)
        .arg(format!("ws://{}", server.local_addr()))
        .arg("/chatter")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    let stdout = child.stdout.take().expect("stdout");
    let (line_tx, line_rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = BufReader::new(stdout).read_line(&mut line);
        let _ = line_tx.send(line);
    });

    // Publish until the client prints what it decoded (it subscribes when
    // it sees the advertise; the protocol does not acknowledge that).
    let log_time: u64 = 1_700_000_000_987_654_321;
    let deadline = Instant::now() + Duration::from_secs(40);
    let line = loop {
        server.publish_cdr("/chatter", STRING_TYPE, STRING_DEFINITION, log_time, &cdr);
        match line_rx.recv_timeout(Duration::from_millis(50)) {
            Ok(line) => break line,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break String::new(),
        }
        assert!(Instant::now() < deadline, "no message decoded within 40 s");
    };
    // Bounded: the client exits once it has printed (or on its own 30 s timeout).
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for node") {
            break status;
        }
        if Instant::now() > deadline + Duration::from_secs(5) {
            let _ = child.kill();
            break child.wait().expect("wait for node");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(
        status.success(),
        "node client: {status}, stderr: {stderr}, stdout: {line}"
    );
    let got: serde_json::Value = serde_json::from_str(line.trim())
        .unwrap_or_else(|e| panic!("client output {line:?} is not JSON: {e}"));
    assert_eq!(got["protocol"], "foxglove.websocket.v1", "{got}");
    assert_eq!(got["serverName"], "convoi npm", "{got}");
    let channel = &got["channel"];
    assert_eq!(channel["topic"], "/chatter", "{got}");
    assert_eq!(channel["encoding"], "cdr", "{got}");
    assert_eq!(channel["schemaName"], STRING_TYPE, "{got}");
    assert_eq!(channel["schemaEncoding"], "ros2msg", "{got}");
    assert_eq!(channel["schema"], STRING_DEFINITION, "{got}");
    assert_eq!(got["timestamp"], log_time.to_string(), "{got}");
    assert_eq!(got["payloadHex"], hex(&cdr), "{got}");
}
