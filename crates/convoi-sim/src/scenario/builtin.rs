//! The scenarios shipped in `config/scenarios/`, compiled in so that
//! `convoi demo` works from any directory.

use super::Scenario;
use crate::error::ScenarioError;
use std::path::Path;

macro_rules! builtin {
    ($($name:literal),* $(,)?) => {
        /// `(name, TOML text)` of every shipped scenario, in the order the docs list them.
        pub const BUILTIN: &[(&str, &str)] = &[
            $(($name, include_str!(concat!("../../../../config/scenarios/", $name, ".toml"))),)*
        ];
    };
}

builtin!(
    "corridor_right",
    "corridor_narrow_mirrored",
    "people_group",
    "people_group_left",
    "terrain_sidewalk",
    "terrain_mirrored",
    "terrain_straight",
    "crosswalk",
    "crosswalk_wide",
    "detour_left",
    "detour_right",
);

/// Every shipped scenario, parsed, as `(name, scenario)`. A shipped file that
/// does not parse (which the tests rule out) is left out; use
/// [`try_builtin_scenarios`] to see why.
pub fn builtin_scenarios() -> Vec<(String, Scenario)> {
    BUILTIN
        .iter()
        .filter_map(|(name, text)| Some((name.to_string(), Scenario::from_toml(text).ok()?)))
        .collect()
}

/// Every shipped scenario, or the first one's problems.
pub fn try_builtin_scenarios() -> Result<Vec<(String, Scenario)>, ScenarioError> {
    BUILTIN
        .iter()
        .map(|(name, text)| {
            Scenario::from_toml(text)
                .map(|s| (name.to_string(), s))
                .map_err(|e| e.in_file(Path::new(&format!("config/scenarios/{name}.toml"))))
        })
        .collect()
}

/// The shipped scenario called `name`.
pub fn builtin(name: &str) -> Option<Result<Scenario, ScenarioError>> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| Scenario::from_toml(text))
}

/// A shipped scenario by name, or else a scenario file by path.
pub fn resolve(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    if let Some(s) = builtin(name_or_path) {
        return s;
    }
    let path = Path::new(name_or_path);
    if path.exists() {
        return Scenario::load(path);
    }
    Err(ScenarioError::Unknown {
        name: name_or_path.to_string(),
        known: BUILTIN
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", "),
    })
}
