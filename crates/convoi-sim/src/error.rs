//! Errors of the simulator's library.

use convoi_core::config::Problem;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A scenario that cannot be used.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The text is not a valid scenario; every problem names its key.
    #[error("{origin}: {} problem(s)\n{}", problems.len(), render(problems))]
    Invalid {
        /// The file name, or `scenario` for text.
        origin: String,
        /// Each problem: dotted key (`region[2].polygon`) and what is wrong.
        problems: Vec<Problem>,
    },
    /// No built-in scenario has that name and no such file exists.
    #[error("no scenario \"{name}\": not a file, and the built-in scenarios are {known}")]
    Unknown {
        /// What was asked for.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
}

fn render(problems: &[Problem]) -> String {
    problems
        .iter()
        .map(|p| format!("  {p}"))
        .collect::<Vec<_>>()
        .join("\n")
}

impl ScenarioError {
    /// The problems (empty for read errors).
    pub fn problems(&self) -> &[Problem] {
        match self {
            ScenarioError::Invalid { problems, .. } => problems,
            _ => &[],
        }
    }

    /// Whether some problem is about `key` (exactly, or a key below it).
    pub fn names_key(&self, key: &str) -> bool {
        self.problems().iter().any(|p| {
            p.key == key
                || p.key.starts_with(&format!("{key}."))
                || p.key.starts_with(&format!("{key}["))
        })
    }

    pub(crate) fn invalid(problems: Vec<Problem>) -> ScenarioError {
        ScenarioError::Invalid {
            origin: "scenario".into(),
            problems,
        }
    }

    pub(crate) fn in_file(self, path: &Path) -> ScenarioError {
        match self {
            ScenarioError::Invalid { problems, .. } => ScenarioError::Invalid {
                origin: path.display().to_string(),
                problems,
            },
            other => other,
        }
    }
}
