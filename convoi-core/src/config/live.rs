//! `[live]`: the live view — the recorded channels served over the Foxglove
//! WebSocket protocol, off by default and on loopback unless said otherwise;
//! goals from its viewers only when asked for, and only on loopback unless
//! said twice.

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
    /// Take a goal a viewer publishes (Foxglove's or Lichtblick's 3D panel,
    /// "Publish pose": a `geometry_msgs/PoseStamped` on the goal topic), as
    /// a goal on `ros.goal_topic` is taken. Off by default; every other
    /// client publish is refused either way. Refused by the config check
    /// when `listen` is not loopback, unless
    /// [`accept_goals_beyond_loopback`](Self::accept_goals_beyond_loopback).
    pub accept_goals: bool,
    /// Allow [`accept_goals`](Self::accept_goals) with a `listen` address
    /// other than loopback: whoever reaches the address can then send the
    /// robot anywhere. Only on a trusted network.
    pub accept_goals_beyond_loopback: bool,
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
    if l.accept_goals
        && !l.accept_goals_beyond_loopback
        && l.address().is_some_and(|a| !a.ip().is_loopback())
    {
        k.problem(
            "live.accept_goals",
            format!(
                "refused with live.listen = {listen:?}, which is not loopback: whoever reaches it could \
                 send the robot anywhere. Listen on 127.0.0.1 and reach it through `ssh -L \
                 8765:127.0.0.1:8765 robot`, or, on a trusted network only, also set \
                 live.accept_goals_beyond_loopback = true"
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problems(listen: &str, accept_goals: bool, beyond: bool) -> Vec<String> {
        let mut k = Checker::default();
        check_live(
            &LiveSection {
                listen: listen.into(),
                accept_goals,
                accept_goals_beyond_loopback: beyond,
            },
            &mut k,
        );
        k.problems.iter().map(|p| p.to_string()).collect()
    }

    #[test]
    fn goals_from_viewers_are_refused_beyond_loopback_unless_said_twice() {
        assert!(problems("127.0.0.1:8765", true, false).is_empty());
        assert!(problems("[::1]:8765", true, false).is_empty());
        assert!(
            problems("", true, false).is_empty(),
            "no live view: nothing to refuse"
        );
        assert!(
            problems("0.0.0.0:8765", false, false).is_empty(),
            "no goals: only the warning at start"
        );
        for listen in ["0.0.0.0:8765", "192.0.2.5:8765", "[::]:8765"] {
            let p = problems(listen, true, false);
            assert_eq!(p.len(), 1, "{p:?}");
            assert!(
                p[0].starts_with("live.accept_goals: refused with live.listen"),
                "{p:?}"
            );
            assert!(
                p[0].contains("live.accept_goals_beyond_loopback = true"),
                "{p:?}"
            );
            assert!(problems(listen, true, true).is_empty());
        }
    }
}
