//! Peak memory with viewers that never read, as issue #21 measured it: a
//! camera-sized message (1280 × 720 × 3 bytes, a raw 720p frame) published
//! at 10 Hz for 20 s to two viewers on 127.0.0.1 that subscribe and then
//! never read. Prints the process's RSS before, its peak (VmHWM) and after,
//! and each viewer's queue and drops. At most `MAX_VIEWERS` viewers.
//!
//! `cargo run --release -p convoi-live --example stalled_viewers_rss [SECONDS] [VIEWERS]`

#[allow(dead_code)]
#[path = "../tests/foxglove_client/mod.rs"]
mod foxglove_client;

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use convoi_live::{LiveServer, MAX_VIEWERS, VIEWER_QUEUE_BYTES};
use foxglove_client::{Client, channel_id};

const FRAME_BYTES: usize = 1280 * 720 * 3;

/// `VmRSS` and `VmHWM` from /proc/self/status, in MB.
fn rss_mb() -> (f64, f64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1000.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let viewers: usize = args
        .next()
        .and_then(|a| a.parse().ok())
        .unwrap_or(2)
        .min(MAX_VIEWERS);
    let server = LiveServer::start(SocketAddr::from(([127, 0, 0, 1], 0)), "rss").expect("start");
    let frame = |n: u64| {
        let mut f = vec![n as u8; FRAME_BYTES];
        f[..8].copy_from_slice(&n.to_le_bytes());
        f
    };
    server.publish_cdr(
        "/camera",
        "sensor_msgs/msg/Image",
        "uint8[] data\n",
        0,
        &frame(0),
    );
    let mut stalled = Vec::new();
    for i in 0..viewers {
        let (mut c, _) = Client::connect_sdk_v1(server.local_addr());
        let channel = c.expect_channel("/camera", Duration::from_secs(10), |_| {});
        c.subscribe(u32::try_from(i).unwrap_or(u32::MAX), channel_id(&channel));
        stalled.push(c);
    }
    // Subscriptions take effect on the server's runtime; give them a moment.
    for _ in 0..100 {
        if server.viewers().iter().all(|v| v.subscriptions == 1) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let (before, _) = rss_mb();
    let start = Instant::now();
    let frames = seconds * 10;
    for n in 1..=frames {
        server.publish_cdr(
            "/camera",
            "sensor_msgs/msg/Image",
            "uint8[] data\n",
            n,
            &frame(n),
        );
        let next = start + Duration::from_millis(100 * n);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
    let (after, peak) = rss_mb();
    println!(
        "{frames} frames of {FRAME_BYTES} B at 10 Hz ({:.0} MB) to {viewers} stalled viewers; budget {} MiB each",
        (frames as f64) * FRAME_BYTES as f64 / 1e6,
        VIEWER_QUEUE_BYTES >> 20
    );
    println!("RSS before {before:.0} MB, peak {peak:.0} MB, after {after:.0} MB");
    for v in server.viewers() {
        println!(
            "viewer {}: queued {} messages ({:.1} MB, peak {:.1} MB), sent {}, dropped {} ({:.0} MB)",
            v.id,
            v.queued_messages,
            v.queued_bytes as f64 / 1e6,
            v.peak_queued_bytes as f64 / 1e6,
            v.sent_messages,
            v.dropped_messages,
            v.dropped_bytes as f64 / 1e6
        );
    }
    drop(stalled);
}
