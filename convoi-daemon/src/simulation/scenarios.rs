//! The scenario a command or a test names: a built-in one by name, or else a
//! scenario file by path; and the one `convoi demo` drives when none is named.

use convoi_sim::{Scenario, ScenarioError};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The scenario `convoi demo` (and `convoi sim serve`) drive when none is named.
pub const DEFAULT_SCENARIO: &str = "corridor_right";

/// Why [`find_scenario`] found none.
#[derive(Debug, Error)]
pub enum FindScenarioError {
    /// No built-in scenario has that name and no such file exists.
    #[error(
        "no scenario \"{name}\": built-in ones are {}; or give a path to a scenario file",
        known.join(", ")
    )]
    UnknownScenario {
        /// What was asked for.
        name: String,
        /// The built-in names, in the order the docs list them.
        known: Vec<String>,
    },
    /// The file exists but is not a scenario that can be used.
    #[error("cannot load scenario {}", path.display())]
    Load {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ScenarioError,
    },
}

/// Finds a built-in scenario by name, or loads a scenario file.
pub fn find_scenario(name: &str) -> Result<Scenario, FindScenarioError> {
    let builtin = convoi_sim::builtin_scenarios();
    if let Some((_, s)) = builtin.iter().find(|(n, _)| n == name) {
        return Ok(s.clone());
    }
    let path = Path::new(name);
    if path.exists() {
        return Scenario::load(path).map_err(|source| FindScenarioError::Load {
            path: path.to_path_buf(),
            source,
        });
    }
    Err(FindScenarioError::UnknownScenario {
        name: name.to_string(),
        known: builtin.into_iter().map(|(n, _)| n).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_scenario_is_built_in() {
        let s = find_scenario(DEFAULT_SCENARIO).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.name(), DEFAULT_SCENARIO);
    }

    #[test]
    fn an_unknown_name_lists_the_built_in_ones() {
        let e = find_scenario("no_such_scenario").expect_err("not a scenario");
        let text = e.to_string();
        assert!(
            text.starts_with(
                "no scenario \"no_such_scenario\": built-in ones are corridor_right, "
            ),
            "{text}"
        );
        assert!(
            text.ends_with("detour_right; or give a path to a scenario file"),
            "{text}"
        );
        assert!(matches!(e, FindScenarioError::UnknownScenario { .. }));
    }

    #[test]
    fn a_file_that_is_not_a_scenario_says_which_file() {
        let dir = std::env::temp_dir().join(format!("convoi-find-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("broken.toml");
        std::fs::write(&path, "this is = not [ a scenario").unwrap();
        let e = find_scenario(&path.display().to_string()).expect_err("not a scenario");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            e.to_string(),
            format!("cannot load scenario {}", path.display())
        );
        assert!(std::error::Error::source(&e).is_some());
    }
}
