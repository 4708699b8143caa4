//! The kernel's real-time facilities, for the control thread: absolute
//! sleeps on `CLOCK_MONOTONIC`, SCHED_FIFO, CPU affinity and locked memory.
//! Linux only; each call reports what it was refused with, never panics.

use std::io;

/// Nanoseconds on `CLOCK_MONOTONIC` (the clock the control thread's
/// deadlines are on; not affected by changes of the system time).
#[allow(clippy::useless_conversion)] // time_t and c_long are i64 on 64-bit Linux only
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec to write to; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    i64::from(ts.tv_sec) * 1_000_000_000 + i64::from(ts.tv_nsec)
}

/// Sleeps until `deadline_ns` on `CLOCK_MONOTONIC` (`TIMER_ABSTIME`: a late
/// wake-up does not push the next deadline back). Retries on signals.
pub fn sleep_until_ns(deadline_ns: i64) {
    let ts = libc::timespec {
        tv_sec: deadline_ns.div_euclid(1_000_000_000) as libc::time_t,
        tv_nsec: deadline_ns.rem_euclid(1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return;
        }
    }
}

/// Puts the calling thread on SCHED_FIFO at `priority` (1–99).
pub fn set_fifo(priority: u8) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: pthread_self() is the calling thread; `param` is a valid sched_param.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::from_raw_os_error(r))
    }
}

/// Pins the calling thread to `cpus`.
pub fn set_affinity(cpus: &[usize]) -> io::Result<()> {
    // SAFETY: an all-zero cpu_set_t is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        if c >= libc::CPU_SETSIZE as usize {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("CPU {c} is beyond CPU_SETSIZE"),
            ));
        }
        // SAFETY: `c` is below CPU_SETSIZE.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: `set` is a valid cpu_set_t of the size passed; 0 is the calling thread.
    let r = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Lowers the calling thread's scheduling priority to `nice` (0–19; Linux
/// `setpriority` on a thread id affects that thread only): for background
/// work such as the recorder's compression, so that it gives way to the
/// robot's other threads as well as to the SCHED_FIFO control thread.
pub fn lower_priority(nice: i32) -> io::Result<()> {
    // SAFETY: gettid takes no arguments and cannot fail.
    let tid = unsafe { libc::gettid() };
    // SAFETY: setpriority takes plain integers.
    let r = unsafe { libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, nice.clamp(0, 19)) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// The CPUs this process may run on other than `reserved` (empty when
/// they are all reserved or the set cannot be read).
pub fn cpus_except(reserved: &[usize]) -> Vec<usize> {
    // SAFETY: an all-zero cpu_set_t is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is a valid cpu_set_t of the size passed; 0 is the calling thread.
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } != 0
    {
        return Vec::new();
    }
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: `c` is below CPU_SETSIZE.
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) } && !reserved.contains(&c))
        .collect()
}

/// Locks the process's current and future memory (`mlockall`), and keeps
/// the heap from ever going back to the kernel (glibc: no trimming, no
/// `mmap` for large blocks): with memory locked, every page the process
/// maps is faulted in at once and every unmap interrupts all its CPUs (TLB
/// shootdown) — a recorder freeing its chunk buffers would do that several
/// times a second. After this, freed memory is reused from the heap.
pub fn lock_memory() -> io::Result<()> {
    // SAFETY: mlockall takes flags only.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: mallopt takes two integers; a refused option leaves glibc's default.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, -1);
        libc::mallopt(libc::M_MMAP_MAX, 0);
    }
    Ok(())
}

/// A resource limit's soft value (`None`: unlimited).
pub fn soft_limit(resource: libc::__rlimit_resource_t) -> io::Result<Option<u64>> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `lim` is a valid rlimit to write to.
    if unsafe { libc::getrlimit(resource, &mut lim) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok((lim.rlim_cur != libc::RLIM_INFINITY).then_some(lim.rlim_cur))
}

/// `RLIMIT_RTPRIO` and `RLIMIT_MEMLOCK` as the process has them.
pub fn rt_limits() -> (Option<u64>, Option<u64>) {
    (
        soft_limit(libc::RLIMIT_RTPRIO).unwrap_or(Some(0)),
        soft_limit(libc::RLIMIT_MEMLOCK).unwrap_or(Some(0)),
    )
}

/// Whether the process runs with effective user id 0.
pub fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// Touches `bytes` of stack, so that the pages are mapped (and, with the
/// memory locked, resident) before the first period.
#[inline(never)]
pub fn prefault_stack<const BYTES: usize>() {
    let buf = [0u8; BYTES];
    std::hint::black_box(&buf);
}
