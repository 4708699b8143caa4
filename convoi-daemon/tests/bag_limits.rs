//! Hostile bags: `convoi bag info` and `convoi replay` under a 1 GiB
//! address-space limit (`prlimit --as`), each waited for at most two
//! minutes (killed after that, and the test fails). A decompression bomb
//! (24 zstd messages of 200 MB of zeros in a 150 KB file) is read as a
//! stream and summed, not held; a message or a chunk over the reader's
//! limits is refused by name, also in a rosbag2 directory; `/dev/zero` and a
//! FIFO are refused as not regular files, at once.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

/// The address-space limit the commands run under, bytes.
const ADDRESS_SPACE: u64 = 1 << 30;

/// The bytes an MCAP file starts and ends with.
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// What a command did: its exit code (`None`: killed by a signal, e.g. the
/// abort of a failed allocation), stdout and stderr.
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs `convoi args…` under [`ADDRESS_SPACE`], at most two minutes.
fn convoi(dir: &Path, args: &[&str]) -> Ran {
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    let mut child = Command::new("prlimit")
        .arg(format!("--as={ADDRESS_SPACE}"))
        .arg("--")
        .arg(env!("CARGO_BIN_EXE_convoi"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("run prlimit (util-linux) with convoi");
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for convoi") {
            break s;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("convoi {args:?} still ran after 120 s: killed");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Ran {
        code: status.code(),
        stdout: std::fs::read_to_string(&out).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
    }
}

fn test_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-bag-limits-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A record: opcode, u64 length, body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

fn string(s: &str) -> Vec<u8> {
    let mut b = (s.len() as u32).to_le_bytes().to_vec();
    b.extend_from_slice(s.as_bytes());
    b
}

/// A zstd frame that decompresses to `prefix` and then `zeros` zero bytes:
/// one raw block, then run-length blocks of 128 KiB (4 bytes each).
fn zstd_zeros(prefix: &[u8], zeros: u64) -> Vec<u8> {
    const BLOCK: u64 = 128 << 10;
    let mut f = 0xFD2F_B528u32.to_le_bytes().to_vec();
    // No content size, not single-segment; a 128 KiB window.
    f.extend_from_slice(&[0x00, 7 << 3]);
    let block = |f: &mut Vec<u8>, size: u64, kind: u32, last: bool| {
        let h = ((size as u32) << 3) | (kind << 1) | u32::from(last);
        f.extend_from_slice(&h.to_le_bytes()[..3]);
    };
    block(&mut f, prefix.len() as u64, 0, zeros == 0);
    f.extend_from_slice(prefix);
    let mut left = zeros;
    while left > 0 {
        let n = left.min(BLOCK);
        left -= n;
        block(&mut f, n, 1, left == 0);
        f.push(0);
    }
    f
}

/// A complete MCAP file: a channel `/bomb`, then one zstd chunk per entry
/// of `messages`, each holding a message of that many zero bytes;
/// `claimed` (if any) replaces each chunk's uncompressed_size.
fn bomb(path: &Path, messages: &[u64], claimed: Option<u64>) {
    let mut file = MAGIC.to_vec();
    let mut header = string("ros2");
    header.extend_from_slice(&string("a decompression bomb"));
    file.extend_from_slice(&record(0x01, &header));
    let mut channel = 1u16.to_le_bytes().to_vec();
    channel.extend_from_slice(&0u16.to_le_bytes()); // no schema
    channel.extend_from_slice(&string("/bomb"));
    channel.extend_from_slice(&string("cdr"));
    channel.extend_from_slice(&0u32.to_le_bytes()); // no metadata
    file.extend_from_slice(&record(0x04, &channel));
    for (i, &n) in messages.iter().enumerate() {
        let t = i as u64 * 100_000_000;
        // The message record's head: opcode, length, channel, sequence, times.
        let mut head = vec![0x05];
        head.extend_from_slice(&(22 + n).to_le_bytes());
        head.extend_from_slice(&1u16.to_le_bytes());
        head.extend_from_slice(&(i as u32).to_le_bytes());
        head.extend_from_slice(&t.to_le_bytes());
        head.extend_from_slice(&t.to_le_bytes());
        let compressed = zstd_zeros(&head, n);
        let mut chunk = t.to_le_bytes().to_vec();
        chunk.extend_from_slice(&t.to_le_bytes());
        let size = claimed.unwrap_or(head.len() as u64 + n);
        chunk.extend_from_slice(&size.to_le_bytes());
        chunk.extend_from_slice(&0u32.to_le_bytes()); // no crc
        chunk.extend_from_slice(&string("zstd"));
        chunk.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&compressed);
        file.extend_from_slice(&record(0x06, &chunk));
    }
    file.extend_from_slice(&record(0x0F, &0u32.to_le_bytes()));
    file.extend_from_slice(&record(0x02, &[0; 20]));
    file.extend_from_slice(MAGIC);
    std::fs::write(path, file).unwrap();
}

fn turtlebot() -> String {
    common::repo()
        .join("config/turtlebot2.toml")
        .display()
        .to_string()
}

/// `ran` ended with an error (exit 1, not an abort) whose text holds `what`.
fn assert_refused(ran: &Ran, what: &str) {
    assert_eq!(
        ran.code,
        Some(1),
        "not a clean error (None: a signal such as an abort):\n{}",
        ran.stderr
    );
    assert!(
        ran.stderr.contains(what),
        "{what:?} not in:\n{}",
        ran.stderr
    );
}

#[test]
fn bag_info_streams_a_decompression_bomb_in_bounded_memory() {
    let dir = test_dir("bomb");
    let file = dir.join("bomb.mcap");
    bomb(&file, &[200_000_000; 24], None);
    let len = std::fs::metadata(&file).unwrap().len();
    assert!(len < 200_000, "the bomb is {len} bytes on disk");
    // Before: every message was held (4.8 GB), and under 1 GiB the
    // allocation failed and aborted.
    let ran = convoi(&dir, &["bag", "info", "--json", file.to_str().unwrap()]);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    let info: serde_json::Value = serde_json::from_str(&ran.stdout).unwrap();
    assert_eq!(info["messages"], 24, "{info}");
    assert_eq!(
        info["topics"]["/bomb"]["bytes"],
        24 * 200_000_000u64,
        "{info}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_chunk_or_message_over_the_limits_is_refused_by_name() {
    let dir = test_dir("over");
    let s = |p: &Path| p.display().to_string();
    // A chunk claiming 600 MB uncompressed (over 512 MiB): refused before
    // it is decompressed, by bag info, replay and in a rosbag2 directory.
    let chunk = dir.join("chunk.mcap");
    bomb(&chunk, &[1000], Some(600_000_000));
    let named = "claims 600000000 bytes uncompressed (its uncompressed_size), over the 536870912-byte limit on a chunk";
    assert_refused(&convoi(&dir, &["bag", "info", &s(&chunk)]), named);
    let config = turtlebot();
    let replay = |bag: &Path| convoi(&dir, &["replay", "--json", "--config", &config, &s(bag)]);
    assert_refused(&replay(&chunk), named);
    let rosbag2 = dir.join("rosbag2");
    std::fs::create_dir_all(&rosbag2).unwrap();
    std::fs::copy(&chunk, rosbag2.join("rosbag2_0.mcap")).unwrap();
    assert_refused(&convoi(&dir, &["bag", "info", &s(&rosbag2)]), named);
    assert_refused(&replay(&rosbag2), named);
    // A message of 300 MB (over 256 MiB) in a chunk within its limit:
    // refused when its record is read, before it is decompressed.
    let message = dir.join("message.mcap");
    bomb(&message, &[300_000_000], None);
    let named = "a message record of 300000022 bytes, over the 268435456-byte limit on a message";
    assert_refused(&convoi(&dir, &["bag", "info", &s(&message)]), named);
    assert_refused(&replay(&message), named);
    // Just over 256 MiB, within the record limit: refused by its topic.
    let just = dir.join("just.mcap");
    bomb(&just, &[(256 << 20) + 1], None);
    let named = "a message on \"/bomb\" at log time 0 ns: 268435457 bytes, over the 268435456-byte limit on a message";
    assert_refused(&convoi(&dir, &["bag", "info", &s(&just)]), named);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dev_zero_and_a_fifo_are_refused_at_once() {
    let dir = test_dir("special");
    let fifo = dir.join("bag.mcap");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    let config = turtlebot();
    for (path, named) in [
        (
            "/dev/zero",
            "/dev/zero: a character device, not a regular file",
        ),
        (
            fifo.to_str().unwrap(),
            "bag.mcap: a FIFO (named pipe), not a regular file",
        ),
    ] {
        // Before: /dev/zero was read until memory ran out (an abort here),
        // and opening the FIFO waited for a writer (killed at 120 s).
        assert_refused(&convoi(&dir, &["bag", "info", path]), named);
        assert_refused(
            &convoi(&dir, &["replay", "--json", "--config", &config, path]),
            named,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
