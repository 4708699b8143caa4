//! Wakes the control thread when a new scan lands in its slot.
//!
//! The control thread plans once per period. Without this it would plan at
//! the period's deadline on whatever scan is newest, so a scan waited up to
//! a period (100 ms at 10 Hz) before the robot reacted to it. With it, the
//! first scan of a period wakes the thread at once; the deadline still
//! wakes it when no scan came (so a missing scan gets its stop on time),
//! and still at most one step runs per period.
//!
//! The writer (the DDS side's scan task) bumps a counter and unparks the
//! thread; neither blocks nor allocates. The thread parks with a timeout to
//! its deadline, which neither allocates nor takes a lock.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::Thread;
use std::time::Duration;

/// The scan counter and the thread waiting for it.
#[derive(Debug, Default)]
pub struct ScanWake {
    seq: AtomicU64,
    waiter: OnceLock<Thread>,
}

/// Why [`ScanWake::wait_until`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woke {
    /// A scan newer than the one seen arrived before the deadline.
    Scan,
    /// The deadline passed first.
    Deadline,
}

impl ScanWake {
    /// A new scan is in its slot: count it and wake the waiting thread.
    pub fn notify(&self) {
        self.seq.fetch_add(1, Ordering::Release);
        if let Some(t) = self.waiter.get() {
            t.unpark();
        }
    }

    /// The number of scans so far.
    pub fn seq(&self) -> u64 {
        self.seq.load(Ordering::Acquire)
    }

    /// Makes the calling thread the one [`notify`](Self::notify) wakes; the
    /// first caller only (one control thread per set of slots).
    pub fn register_current(&self) -> bool {
        self.waiter.set(std::thread::current()).is_ok()
    }

    /// Waits until a scan after `seen` arrives or `now() >= deadline_ns`.
    /// `now` is the monotonic clock in ns (injected for tests).
    pub fn wait_until(&self, seen: u64, deadline_ns: i64, now: impl Fn() -> i64) -> Woke {
        loop {
            if self.seq() != seen {
                return Woke::Scan;
            }
            let left = deadline_ns - now();
            if left <= 0 {
                return Woke::Deadline;
            }
            // Unparked by `notify`, by the timeout, or spuriously: check again.
            std::thread::park_timeout(Duration::from_nanos(left as u64));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Instant;

    fn mono() -> i64 {
        crate::pipeline::rt_sys::monotonic_ns()
    }

    #[test]
    fn a_scan_wakes_the_waiter_before_its_deadline() {
        let wake = Arc::new(ScanWake::default());
        let seen = wake.seq();
        let (tx, rx) = std::sync::mpsc::channel();
        let w = wake.clone();
        let waiter = std::thread::spawn(move || {
            assert!(w.register_current());
            tx.send(()).unwrap();
            let start = Instant::now();
            // A deadline 10 s away: only the scan can end the wait in time.
            let woke = w.wait_until(seen, mono() + 10_000_000_000, mono);
            (woke, start.elapsed())
        });
        rx.recv().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        wake.notify();
        let (woke, took) = waiter.join().unwrap();
        assert_eq!(woke, Woke::Scan);
        assert!(took < Duration::from_secs(5), "woke after {took:?}");
        assert_eq!(wake.seq(), seen + 1);
    }

    #[test]
    fn without_a_scan_the_deadline_ends_the_wait() {
        let wake = ScanWake::default();
        assert!(wake.register_current());
        let deadline = mono() + 30_000_000;
        assert_eq!(wake.wait_until(wake.seq(), deadline, mono), Woke::Deadline);
        assert!(mono() >= deadline);
    }

    #[test]
    fn a_scan_that_came_before_the_wait_returns_at_once() {
        let wake = ScanWake::default();
        let seen = wake.seq();
        wake.notify();
        // Nobody registered: notify only counts.
        assert_eq!(wake.wait_until(seen, i64::MAX, mono), Woke::Scan);
        assert!(wake.register_current());
        assert!(!wake.register_current(), "a second waiter is refused");
    }
}
