//! A panic in any thread of `convoi run` must not leave the robot driving on
//! its last twist (a base without a command timeout keeps it). Once
//! [`install`]ed, the panic hook (after the default one has printed the
//! message) logs it, sets [`panicked`], wakes the cmd_vel thread — which ends
//! its loop and publishes a zero twist three times — and wakes the main
//! loop ([`wait`]), which deactivates as for SIGTERM (files closed) and
//! exits 70 (EX_SOFTWARE). A panic in the cmd_vel thread itself is caught
//! there and ends in the same zero twists.
//!
//! A panic in the main thread unwinds it: the hook has already stopped the
//! cmd_vel thread's loop (zero twists), and the process exits 101.
//!
//! Debug builds only: `CONVOI_DEBUG_PANIC=THREAD@SECONDS` (THREAD `control`,
//! `cmd_vel` or `main`) panics that thread once SECONDS have passed since
//! [`install`], for the tests (`dds_stop.rs`); release builds do not read it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once, OnceLock};
use std::thread::Thread;
#[cfg(debug_assertions)]
use std::time::{Duration, Instant};

static PANICKED: AtomicBool = AtomicBool::new(false);
static FIRST: OnceLock<String> = OnceLock::new();
static NOTIFY: tokio::sync::Notify = tokio::sync::Notify::const_new();
static WAKE: Mutex<Vec<Thread>> = Mutex::new(Vec::new());
static INSTALL: Once = Once::new();

/// Installs the hook (once per process; later calls do nothing).
pub fn install() {
    INSTALL.call_once(|| {
        inject_setup();
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            default(info);
            let thread = std::thread::current();
            let payload = info.payload();
            let message = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
                .unwrap_or("(no message)");
            let what = format!(
                "thread {} panicked{}: {message}",
                thread.name().unwrap_or("(unnamed)"),
                info.location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()))
                    .unwrap_or_default()
            );
            tracing::error!("{what}: stopping the robot");
            let _ = FIRST.set(what);
            PANICKED.store(true, Ordering::SeqCst);
            // try_lock: a panic while the list is being written waits for nobody.
            if let Ok(threads) = WAKE.try_lock() {
                for t in threads.iter() {
                    t.unpark();
                }
            }
            NOTIFY.notify_one();
        }));
    });
}

/// Whether a thread panicked since [`install`].
pub fn panicked() -> bool {
    PANICKED.load(Ordering::SeqCst)
}

/// `thread` is unparked on a panic (the cmd_vel thread, parked on its mailbox).
pub fn wake_on_panic(thread: Thread) {
    if let Ok(mut threads) = WAKE.lock() {
        threads.push(thread);
    }
}

/// Waits for a panic; returns its message (thread and text).
pub async fn wait() -> String {
    loop {
        if panicked() {
            return FIRST
                .get()
                .cloned()
                .unwrap_or_else(|| "a thread panicked".into());
        }
        NOTIFY.notified().await;
    }
}

#[cfg(debug_assertions)]
static INJECT: OnceLock<Option<(String, Instant, Duration)>> = OnceLock::new();

/// Reads `CONVOI_DEBUG_PANIC` once (debug builds).
fn inject_setup() {
    #[cfg(debug_assertions)]
    INJECT.get_or_init(|| {
        let v = std::env::var("CONVOI_DEBUG_PANIC").ok()?;
        let (thread, at) = v.split_once('@')?;
        let at: f64 = at
            .parse()
            .ok()
            .filter(|s: &f64| s.is_finite() && *s >= 0.0)?;
        tracing::warn!("CONVOI_DEBUG_PANIC: the {thread} thread will panic after {at} s");
        Some((
            thread.to_string(),
            Instant::now(),
            Duration::from_secs_f64(at),
        ))
    });
}

/// Debug builds: panics when `CONVOI_DEBUG_PANIC` names `thread` and its
/// time has come. Release builds: nothing. Allocates nothing until it panics.
#[inline]
pub fn inject(thread: &str) {
    #[cfg(debug_assertions)]
    if let Some(Some((name, since, after))) = INJECT.get()
        && name == thread
        && since.elapsed() >= *after
    {
        panic!("CONVOI_DEBUG_PANIC: a panic injected into the {thread} thread");
    }
    #[cfg(not(debug_assertions))]
    let _ = thread;
}
