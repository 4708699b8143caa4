//! What came of `convoi sim serve` ([`super::serve::Server::serve`]): how it
//! ended, the outcome, and the report it writes as JSON (`--report`).

use std::path::Path;

use super::serve::ServeError;

/// How serving ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The sim time ran out.
    Duration,
    /// The robot stood at the goal (`exit_at_goal`).
    Goal,
    /// A stop signal, by name (`SIGTERM`, …).
    Signal(&'static str),
}

impl Ended {
    /// As the summary and the report say it: `--duration`, `goal` or the signal.
    pub fn as_str(self) -> &'static str {
        match self {
            Ended::Duration => "--duration",
            Ended::Goal => "goal",
            Ended::Signal(name) => name,
        }
    }
}

/// What came of serving.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeReport {
    /// The scenario's name.
    pub scenario: String,
    /// Whether the robot came within the goal tolerance at some step.
    pub reached_goal: bool,
    /// How it ended.
    pub ended: Ended,
    /// Collisions counted by the world.
    pub collisions: usize,
    /// Sim time at the end, seconds.
    pub duration_s: f64,
    /// cmd_vel messages received.
    pub twists_received: u64,
    /// The robot's pose at the end, world frame.
    pub final_pose: convoi_core::frames::Pose2,
    /// The goal, world frame.
    pub goal: (f64, f64),
    /// The robot's position at the start and after every step.
    pub trajectory: Vec<(f64, f64)>,
}

impl ServeReport {
    /// The report as JSON (the trajectory thinned to every tenth step).
    pub fn to_json(&self) -> serde_json::Value {
        let pose = self.final_pose;
        serde_json::json!({
            "scenario": self.scenario,
            "reached_goal": self.reached_goal,
            "ended": self.ended.as_str(),
            "collisions": self.collisions,
            "duration_s": self.duration_s,
            "twists_received": self.twists_received,
            "final_pose": [pose.x, pose.y, pose.yaw],
            "goal": [self.goal.0, self.goal.1],
            "trajectory": self.trajectory.iter().step_by(10).collect::<Vec<_>>(),
        })
    }

    /// Writes [`Self::to_json`], pretty, to `path`.
    pub fn write(&self, path: &Path) -> Result<(), ServeError> {
        let text = format!("{:#}", self.to_json());
        std::fs::write(path, text).map_err(|source| ServeError::Report {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_says_how_it_ended_and_thins_the_trajectory() {
        let report = ServeReport {
            scenario: "corridor".into(),
            reached_goal: false,
            ended: Ended::Signal("SIGTERM"),
            collisions: 2,
            duration_s: 1.5,
            twists_received: 7,
            final_pose: convoi_core::frames::Pose2::new(1.0, 2.0, 0.5),
            goal: (3.0, 4.0),
            trajectory: (0..21).map(|i| (i as f64, 0.0)).collect(),
        };
        let json = report.to_json();
        assert_eq!(json["ended"], "SIGTERM");
        assert_eq!(json["final_pose"], serde_json::json!([1.0, 2.0, 0.5]));
        assert_eq!(
            json["trajectory"],
            serde_json::json!([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
        );
        let pretty = serde_json::to_string_pretty(&json).expect("JSON");
        assert_eq!(format!("{json:#}"), pretty, "what write() writes");
        assert_eq!(Ended::Duration.as_str(), "--duration");
        assert_eq!(Ended::Goal.as_str(), "goal");
    }
}
