//! The sd_notify protocol (`man sd_notify`): READY=1, STATUS=…, STOPPING=1
//! and WATCHDOG=1 as datagrams to `$NOTIFY_SOCKET` (a path, or `@name` in
//! the abstract namespace). Written out here rather than taken from a crate
//! so that the socket can be given explicitly (tests bind their own) and the
//! watchdog follows the control thread's heartbeat, not a timer of its own.

use crate::pipeline::realtime::LoopStats;
use std::io;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// A connection to systemd's notification socket (or nothing, outside systemd).
#[derive(Debug)]
pub struct Notifier {
    target: Option<(UnixDatagram, SocketAddr)>,
}

impl Notifier {
    /// From `$NOTIFY_SOCKET`; without it every message is a no-op.
    pub fn from_env() -> io::Result<Self> {
        match std::env::var("NOTIFY_SOCKET") {
            Ok(path) if !path.is_empty() => Self::to(&path),
            _ => Ok(Self { target: None }),
        }
    }

    /// To the socket at `path` (`@name`: abstract namespace).
    pub fn to(path: &str) -> io::Result<Self> {
        let addr = match path.strip_prefix('@') {
            Some(name) => {
                use std::os::linux::net::SocketAddrExt;
                SocketAddr::from_abstract_name(name.as_bytes())?
            }
            None => SocketAddr::from_pathname(path)?,
        };
        Ok(Self {
            target: Some((UnixDatagram::unbound()?, addr)),
        })
    }

    /// Whether messages go anywhere.
    pub fn enabled(&self) -> bool {
        self.target.is_some()
    }

    /// Sends one message (`KEY=value` lines).
    pub fn send(&self, message: &str) -> io::Result<()> {
        match &self.target {
            Some((socket, addr)) => socket.send_to_addr(message.as_bytes(), addr).map(|_| ()),
            None => Ok(()),
        }
    }
}

/// The watchdog interval systemd asks for (`WATCHDOG_USEC`, for this process
/// when `WATCHDOG_PID` names it).
pub fn watchdog_interval() -> Option<Duration> {
    if let Ok(pid) = std::env::var("WATCHDOG_PID")
        && pid.trim().parse::<u32>().ok() != Some(std::process::id())
    {
        return None;
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.trim().parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

/// Sends WATCHDOG=1 every `interval / 2` while the control thread's
/// heartbeat moves; when it stands still the pings stop, and systemd, after
/// its interval, kills and restarts the service.
pub fn spawn_watchdog(
    notifier: Arc<Notifier>,
    stats: Arc<LoopStats>,
    interval: Duration,
    stop: Arc<AtomicBool>,
) -> io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("convoi-watchdog".into())
        .spawn(move || {
            let half = interval / 2;
            let mut last = stats.heartbeat.load(Ordering::Acquire);
            let mut stuck_logged = false;
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(half);
                let beat = stats.heartbeat.load(Ordering::Acquire);
                if beat != last {
                    last = beat;
                    stuck_logged = false;
                    if let Err(e) = notifier.send("WATCHDOG=1") {
                        tracing::warn!("sd_notify WATCHDOG=1: {e}");
                    }
                } else if !stuck_logged {
                    stuck_logged = true;
                    tracing::error!(
                        "the control thread has not run for {half:?}: no WATCHDOG=1 until it does"
                    );
                }
            }
        })
}
