//! The signals that stop `convoi run`: SIGTERM (systemd), SIGINT (Ctrl-C),
//! SIGHUP (the terminal or ssh session went away) and SIGQUIT (Ctrl-\).
//! Once [`StopSignals::install`]ed, none of them ends the process at once:
//! each goes through deactivate (zero twist three times, files closed, exit 0).

use tokio::signal::unix::{Signal, SignalKind, signal};

/// The handlers of the four stop signals.
#[derive(Debug)]
pub struct StopSignals {
    term: Signal,
    int: Signal,
    hup: Signal,
    quit: Signal,
}

impl StopSignals {
    /// Installs the handlers on `runtime`'s signal driver. A signal that
    /// comes before [`Self::recv`] is kept for it.
    pub fn install(runtime: &tokio::runtime::Handle) -> std::io::Result<Self> {
        let _inside = runtime.enter();
        Ok(Self {
            term: signal(SignalKind::terminate())?,
            int: signal(SignalKind::interrupt())?,
            hup: signal(SignalKind::hangup())?,
            quit: signal(SignalKind::quit())?,
        })
    }

    /// The next stop signal's name.
    pub async fn recv(&mut self) -> &'static str {
        tokio::select! {
            _ = self.term.recv() => "SIGTERM",
            _ = self.int.recv() => "SIGINT",
            _ = self.hup.recv() => "SIGHUP",
            _ = self.quit.recv() => "SIGQUIT",
        }
    }
}
