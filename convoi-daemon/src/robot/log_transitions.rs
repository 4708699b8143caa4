//! Log lines a person can follow: one INFO line when an input goes stale
//! and one when it comes back, and one when the driving mode changes
//! (following the VLM's reference path, or not and why), each kind at most
//! once per [`LINE_EVERY`] (the lines held back are counted in the next).
//! How goals end is logged by the goal task ([`super::goals::log_ended`]),
//! the daemon's mode at activation by [`super::daemon`].
//!
//! Fed once a second with what [`super::diagnostics`] found, so that the
//! log, `/diagnostics` and the status agree.

use super::diagnostics::Freshness;
use super::log_once::RateLimit;
use convoi_core::config::PlatformConfig;
use std::time::{Duration, Instant};

/// At most one line of a kind (an input going stale, a mode change) this often.
pub const LINE_EVERY: Duration = Duration::from_secs(10);

/// One input's lines.
#[derive(Debug)]
pub struct InputLines {
    label: &'static str,
    topic: String,
    limit: String,
    consequence: &'static str,
    /// Since when it is stale, and whether that was said.
    stale: Option<(Instant, bool)>,
    /// Whether it was ever fresh (before that it is not "stale", only absent).
    seen: bool,
    rate: RateLimit,
}

impl InputLines {
    /// Lines for input `label` on `topic`, whose freshness limit is
    /// `limit` (`planner.stale_after 0.5 s`), with what its absence does.
    pub fn new(
        label: &'static str,
        topic: impl Into<String>,
        limit: impl Into<String>,
        consequence: &'static str,
    ) -> Self {
        Self {
            label,
            topic: topic.into(),
            limit: limit.into(),
            consequence,
            stale: None,
            seen: false,
            rate: RateLimit::new(LINE_EVERY),
        }
    }

    /// The line for `now`'s freshness, if one is due (and not held back).
    pub fn observe(&mut self, freshness: Freshness, now: Instant) -> Option<String> {
        match (freshness, self.stale) {
            (Freshness::Fresh, None) => {
                self.seen = true;
                None
            }
            (Freshness::Fresh, Some((since, said))) => {
                self.stale = None;
                self.seen = true;
                said.then(|| {
                    format!(
                        "{} back on {} after {:.1} s",
                        self.label,
                        self.topic,
                        now.duration_since(since).as_secs_f64()
                    )
                })
            }
            (Freshness::Stale { age }, None) if self.seen => {
                let held = self.rate.ready();
                self.stale = Some((now, held.is_some()));
                held.map(|held| {
                    let when = if age < 0.0 {
                        format!("the newest is stamped {:.1} s in the future", -age)
                    } else {
                        format!("none for {age:.1} s")
                    };
                    let more = if held > 0 {
                        format!(" ({held} more time(s) since the last line)")
                    } else {
                        String::new()
                    };
                    format!(
                        "{} stale on {}: {when} ({}); {}{more}",
                        self.label, self.topic, self.limit, self.consequence
                    )
                })
            }
            (Freshness::Never, None) if self.seen => {
                self.stale = Some((now, false));
                None
            }
            _ => None,
        }
    }
}

/// The driving mode's lines: following the reference path or not.
#[derive(Debug)]
pub struct ModeLines {
    following: bool,
    rate: RateLimit,
}

impl Default for ModeLines {
    fn default() -> Self {
        Self {
            following: false,
            rate: RateLimit::new(LINE_EVERY),
        }
    }
}

impl ModeLines {
    /// The line when whether the robot follows a reference path changed
    /// (`why` not: the reason), if one is due.
    pub fn observe(&mut self, following: bool, why: Option<&str>) -> Option<String> {
        if following == self.following {
            return None;
        }
        self.following = following;
        let held = self.rate.ready()?;
        let more = if held > 0 {
            format!(" ({held} more change(s) since the last line)")
        } else {
            String::new()
        };
        Some(if following {
            format!("mode: following the VLM's reference path{more}")
        } else {
            format!(
                "mode: driving toward the goal without a reference path: {}{more}",
                why.unwrap_or("none yet")
            )
        })
    }
}

/// The lines of every input (scan, odometry, camera) and of the mode.
#[derive(Debug)]
pub struct Transitions {
    /// Scan, odometry, camera.
    pub inputs: [InputLines; 3],
    /// The driving mode (CoNVOI only).
    pub mode: ModeLines,
}

impl Transitions {
    /// The lines of the scan, odometry and camera `topics` with
    /// `platform`'s limits.
    pub fn new(topics: &[String; 3], platform: &PlatformConfig) -> Self {
        let stale = format!("planner.stale_after {} s", platform.planner.stale_after);
        Self {
            inputs: [
                InputLines::new("scan", &topics[0], stale.clone(), "the robot is stopped"),
                InputLines::new("odometry", &topics[1], stale, "the robot is stopped"),
                InputLines::new(
                    "camera",
                    &topics[2],
                    format!("ros.image_max_age_s {} s", platform.ros.image_max_age_s),
                    "no VLM queries meanwhile",
                ),
            ],
            mode: ModeLines::default(),
        }
    }

    /// Logs, at INFO, what changed since the last call.
    pub fn log(&mut self, inputs: [Freshness; 3], following: Option<(bool, Option<&str>)>) {
        let now = Instant::now();
        for (lines, f) in self.inputs.iter_mut().zip(inputs) {
            if let Some(line) = lines.observe(f, now) {
                tracing::info!(input = lines.label, "{line}");
            }
        }
        if let Some((following, why)) = following
            && let Some(line) = self.mode.observe(following, why)
        {
            tracing::info!("{line}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan() -> InputLines {
        InputLines::new(
            "scan",
            "/scan",
            "planner.stale_after 0.5 s",
            "the robot is stopped",
        )
    }

    #[test]
    fn stale_and_back_are_one_line_each_and_a_flood_is_held_back() {
        let mut l = scan();
        let t = Instant::now();
        assert_eq!(
            l.observe(Freshness::Never, t),
            None,
            "not stale before the first"
        );
        assert_eq!(l.observe(Freshness::Fresh, t), None);
        assert_eq!(
            l.observe(Freshness::Stale { age: 0.7 }, t).as_deref(),
            Some(
                "scan stale on /scan: none for 0.7 s (planner.stale_after 0.5 s); \
                 the robot is stopped"
            )
        );
        assert_eq!(
            l.observe(Freshness::Stale { age: 1.7 }, t),
            None,
            "said once"
        );
        let back = l
            .observe(Freshness::Fresh, t + Duration::from_millis(5300))
            .expect("back");
        assert_eq!(back, "scan back on /scan after 5.3 s");
        // Again within LINE_EVERY: held back, and so is its "back".
        assert_eq!(l.observe(Freshness::Stale { age: 0.6 }, t), None);
        assert_eq!(l.observe(Freshness::Fresh, t), None);
        for _ in 0..3 {
            l.observe(Freshness::Stale { age: 0.6 }, t);
            l.observe(Freshness::Fresh, t);
        }
        // A line of a later interval says how many were held back.
        let mut quick = InputLines {
            rate: RateLimit::new(Duration::ZERO),
            ..scan()
        };
        quick.observe(Freshness::Fresh, t);
        let line = quick
            .observe(Freshness::Stale { age: -2.0 }, t)
            .expect("a line");
        assert!(line.contains("stamped 2.0 s in the future"), "{line}");
    }

    #[test]
    fn the_mode_line_says_why_and_is_rate_limited() {
        let mut m = ModeLines::default();
        assert_eq!(m.observe(false, Some("starting")), None, "no change");
        assert_eq!(
            m.observe(true, None).as_deref(),
            Some("mode: following the VLM's reference path")
        );
        assert_eq!(
            m.observe(false, Some("the path lies behind the robot")),
            None
        );
        let mut m = ModeLines {
            following: true,
            rate: RateLimit::new(Duration::ZERO),
        };
        assert_eq!(
            m.observe(false, Some("the path lies behind the robot"))
                .as_deref(),
            Some(
                "mode: driving toward the goal without a reference path: \
                 the path lies behind the robot"
            )
        );
    }
}
