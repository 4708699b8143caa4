//! The systemd watchdog follows the control thread: WATCHDOG=1 reaches the
//! NOTIFY_SOCKET (a datagram socket the test binds) at half the interval
//! while the thread runs, and stops once the thread is stuck — here its
//! clock call hangs mid-period, as a thread blocked in the kernel would.

use convoi_core::config::parse_platform;
use convoi_core::time::Stamp;
use convoi_daemon::pipeline::control::ControlLoop;
use convoi_daemon::pipeline::mailbox::mailbox;
use convoi_daemon::pipeline::realtime::{ControlThread, RealtimeOptions, StepOutput};
use convoi_daemon::pipeline::slots::InputSlots;
use convoi_daemon::robot::systemd::{Notifier, spawn_watchdog};
use std::os::unix::net::UnixDatagram;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[test]
fn no_watchdog_ping_once_the_control_thread_is_stuck() {
    let dir = std::env::temp_dir().join(format!("convoi-watchdog-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();

    let platform = parse_platform("").unwrap();
    let epoch = Instant::now();
    let release = Arc::new(AtomicBool::new(false));
    let hang = release.clone();
    // The clock hangs from 1.5 s on (bounded: released by the test, or after 20 s).
    let clock = move || {
        if epoch.elapsed() > Duration::from_millis(1500) {
            let until = Instant::now() + Duration::from_secs(20);
            while !hang.load(Ordering::Relaxed) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        Stamp(epoch.elapsed().as_nanos() as i64)
    };
    let (writer, _reader) = mailbox(StepOutput::default());
    let thread = ControlThread::spawn(
        ControlLoop::new(&platform),
        Arc::new(InputSlots::default()),
        RealtimeOptions {
            rate_hz: 50.0,
            ..RealtimeOptions::default()
        },
        clock,
        writer,
    )
    .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let notifier = Arc::new(Notifier::to(path.to_str().unwrap()).unwrap());
    let watchdog = spawn_watchdog(
        notifier,
        thread.stats(),
        Duration::from_millis(200),
        stop.clone(),
    )
    .unwrap();
    let mut pings = Vec::new();
    let mut buf = [0u8; 256];
    while epoch.elapsed() < Duration::from_secs(3) {
        if let Ok(n) = socket.recv(&mut buf) {
            assert_eq!(&buf[..n], b"WATCHDOG=1");
            pings.push(epoch.elapsed());
        }
    }
    release.store(true, Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    let _ = watchdog.join();
    assert!(thread.stop().is_some());
    let before: Vec<_> = pings
        .iter()
        .filter(|t| **t < Duration::from_millis(1400))
        .collect();
    let after: Vec<_> = pings
        .iter()
        .filter(|t| **t > Duration::from_millis(1800))
        .collect();
    // Every 100 ms while running (about 13 by 1.4 s; the machine may be busy).
    assert!(
        before.len() >= 8,
        "only {} pings while running: {pings:?}",
        before.len()
    );
    assert!(after.is_empty(), "pings while stuck: {after:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
