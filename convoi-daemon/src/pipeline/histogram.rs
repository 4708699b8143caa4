//! A lock-free histogram of durations for the real-time path: recording is
//! one atomic add into a fixed array (no allocation, no lock), so the
//! control thread can record its own period error; anyone can read the
//! quantiles at any time.

use std::sync::atomic::{AtomicU64, Ordering};

/// 1 µs buckets up to 2 ms, then 100 µs buckets up to 200 ms, then overflow.
const FINE: usize = 2000;
const COARSE: usize = 1980;
const BUCKETS: usize = FINE + COARSE + 1;

/// Durations in nanoseconds, bucketed.
pub struct Histogram {
    buckets: Box<[AtomicU64]>,
    max_ns: AtomicU64,
    count: AtomicU64,
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram")
            .field("count", &self.count())
            .finish_non_exhaustive()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            buckets: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            max_ns: AtomicU64::new(0),
            count: AtomicU64::new(0),
        }
    }
}

fn bucket(ns: u64) -> usize {
    let us = (ns / 1000) as usize;
    if us < FINE {
        us
    } else {
        (FINE + (us - FINE) / 100).min(BUCKETS - 1)
    }
}

/// The upper edge of bucket `i`, nanoseconds.
fn upper_ns(i: usize) -> u64 {
    if i < FINE {
        (i as u64 + 1) * 1000
    } else {
        (FINE as u64 + (i - FINE) as u64 * 100 + 100) * 1000
    }
}

/// Quantiles of a histogram.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Samples.
    pub count: u64,
    /// Median, µs (bucket upper edge).
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Largest sample, µs (exact).
    pub max_us: f64,
}

impl Histogram {
    /// Records one duration. Lock-free, allocation-free.
    pub fn record(&self, ns: u64) {
        self.buckets[bucket(ns)].fetch_add(1, Ordering::Relaxed);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }

    /// Forgets every sample.
    pub fn reset(&self) {
        for b in self.buckets.iter() {
            b.store(0, Ordering::Relaxed);
        }
        self.max_ns.store(0, Ordering::Relaxed);
        self.count.store(0, Ordering::Relaxed);
    }

    /// The quantiles so far (bucket resolution: 1 µs below 2 ms, 100 µs above).
    pub fn summary(&self) -> Summary {
        let counts: Vec<u64> = self
            .buckets
            .iter()
            .map(|b| b.load(Ordering::Relaxed))
            .collect();
        let total: u64 = counts.iter().sum();
        let max_ns = self.max_ns.load(Ordering::Relaxed);
        let quantile = |q: f64| -> f64 {
            if total == 0 {
                return 0.0;
            }
            let rank = ((q * total as f64).ceil() as u64).max(1);
            let mut seen = 0;
            for (i, &c) in counts.iter().enumerate() {
                seen += c;
                if seen >= rank {
                    return upper_ns(i).min(max_ns.max(1)) as f64 / 1000.0;
                }
            }
            max_ns as f64 / 1000.0
        };
        Summary {
            count: total,
            p50_us: quantile(0.5),
            p99_us: quantile(0.99),
            p999_us: quantile(0.999),
            max_us: max_ns as f64 / 1000.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_within_a_bucket() {
        let h = Histogram::default();
        assert_eq!(h.summary().count, 0);
        for i in 0..1000u64 {
            h.record(i * 1000 + 500); // 0.5 µs … 999.5 µs
        }
        h.record(50_000_000); // one 50 ms outlier
        let s = h.summary();
        assert_eq!(s.count, 1001);
        assert!((s.p50_us - 501.0).abs() <= 1.0, "{s:?}");
        assert!((s.p99_us - 991.0).abs() <= 1.0, "{s:?}");
        assert_eq!(s.max_us, 50_000.0);
        h.reset();
        assert_eq!(h.summary().count, 0);
    }
}
