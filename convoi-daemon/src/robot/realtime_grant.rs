//! What the kernel granted the daemon for real time: the memory lock it
//! asks for, and the one line (and the `realtime.required` check) that says
//! what it got.

use super::daemon_errors::ActivateError;
use crate::pipeline::realtime::Granted;
use crate::pipeline::rt_sys;
use convoi_core::config::RealtimeSection;

/// Locks memory when it cannot starve the process later: only with an
/// unlimited RLIMIT_MEMLOCK (or as root), since with MCL_FUTURE every later
/// allocation must fit under the limit.
pub(super) fn lock_memory(wanted: bool) -> Result<(), String> {
    if !wanted {
        return Err("not asked for (realtime.lock_memory = false)".into());
    }
    let (_, memlock) = rt_sys::rt_limits();
    if memlock.is_some() && !rt_sys::is_root() {
        return Err(format!(
            "RLIMIT_MEMLOCK is {} bytes, not unlimited (LimitMEMLOCK=infinity in the unit)",
            memlock.unwrap_or(0)
        ));
    }
    rt_sys::lock_memory().map_err(|e| e.to_string())
}

/// Logs what was granted (`real time: SCHED_FIFO …; memory lock …; CPU
/// affinity …`; at WARN when SCHED_FIFO is refused); with `realtime.required = true`, a refused SCHED_FIFO or
/// memory lock is an error.
pub(super) fn report(
    granted: &Granted,
    memory: &Result<(), String>,
    rt: &RealtimeSection,
) -> Result<(), ActivateError> {
    let (rtprio, memlock) = rt_sys::rt_limits();
    let say = |r: &Option<Result<String, String>>| match r {
        None => "not asked for".to_string(),
        Some(Ok(s)) => s.clone(),
        Some(Err(e)) => format!("refused ({e})"),
    };
    let line = format!(
        "real time: SCHED_FIFO {}; memory lock {}; CPU affinity {} (RLIMIT_RTPRIO {}, RLIMIT_MEMLOCK {})",
        say(&granted
            .fifo
            .clone()
            .map(|r| r.map(|p| format!("granted at priority {p}")))),
        match memory {
            Ok(()) => "granted".to_string(),
            Err(e) => format!("not granted: {e}"),
        },
        say(&granted
            .affinity
            .clone()
            .map(|r| r.map(|c| format!("granted {c:?}")))),
        rtprio.map_or("unlimited".into(), |v| v.to_string()),
        memlock.map_or("unlimited".into(), |v| v.to_string()),
    );
    // SCHED_FIFO asked for and refused: the control loop runs at normal
    // priority, a warning.
    if matches!(granted.fifo, Some(Err(_))) {
        tracing::warn!("{line}");
    } else {
        tracing::info!("{line}");
    }
    if rt.required && (!matches!(granted.fifo, Some(Ok(_))) || (rt.lock_memory && memory.is_err()))
    {
        return Err(ActivateError::RealtimeRequired);
    }
    Ok(())
}
