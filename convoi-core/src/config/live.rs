//! `[live]`: the live view — the recorded channels served over the Foxglove
//! WebSocket protocol, off by default and on loopback unless said otherwise.

use serde::{Deserialize, Serialize};

use super::validate::Checker;

/// `[live]`
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LiveSection {
    /// `host:port` the Foxglove WebSocket server listens on, e.g.
    /// `127.0.0.1:8765`; empty: no live view (and no listening port). An
    /// address other than loopback exposes the camera and the decisions to
    /// the network: only on a trusted one.
    pub listen: String,
}

impl LiveSection {
    /// The address to listen on, `None` when the live view is off.
    pub fn address(&self) -> Option<std::net::SocketAddr> {
        self.listen.trim().parse().ok()
    }
}

/// Checks `[live]`.
pub(crate) fn check_live(l: &LiveSection, k: &mut Checker) {
    let listen = l.listen.trim();
    if !listen.is_empty() && listen.parse::<std::net::SocketAddr>().is_err() {
        k.problem(
            "live.listen",
            format!(
                "{listen:?} is not an address with a port, like \"127.0.0.1:8765\" (empty: off)"
            ),
        );
    }
}
