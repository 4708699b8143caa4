//! Configuration: the platform TOML and the context catalogue, parsed and
//! validated with every problem reported at once, each naming its key.
//!
//! Unknown keys are rejected (all of them are listed, not just the first);
//! type errors name the key and line; value checks name the key, the value
//! and the allowed range. Parsing is pure: the caller reads the file.

mod camera;
mod catalogue;
mod clip;
mod goal;
mod live;
mod loaded;
mod platform;
mod platform_rules;
pub mod polygon;
mod record;
mod ros;
mod validate;

pub use camera::CameraSection;
pub use catalogue::{
    BEHAVIOUR_PLACEHOLDER, Catalogue, Context, MARKERS_PLACEHOLDER, PromptSection,
    validate_catalogue,
};
pub use clip::{ClipExecutionProvider, ClipModels, ClipNames, ClipPrecision, ClipSection};
pub use goal::GoalSection;
pub use live::LiveSection;
pub use loaded::LoadedConfig;
pub use platform::{
    ContextsSection, Environment, GridSection, LidarSection, MarkingSection, MaxTokensKey,
    PlannerSection, PlatformConfig, PlatformSection, ProviderKind, ReferenceSection, RobotSection,
    VlmProviderEntry, VlmSection,
};
pub use platform_rules::validate_platform;
pub use record::RecordSection;
pub use ros::{CmdVelType, Extrinsics, ImageTransport, RealtimeSection, RosSection};
pub use validate::Problem;

use serde::de::DeserializeOwned;
use thiserror::Error;

/// A config that cannot be used, with every problem found.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{}", render(.0))]
pub struct ConfigError(pub Vec<Problem>);

fn render(problems: &[Problem]) -> String {
    problems
        .iter()
        .map(|p| p.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

impl ConfigError {
    /// The problems, in file order where known.
    pub fn problems(&self) -> &[Problem] {
        &self.0
    }
}

/// Parses and validates a platform file.
pub fn parse_platform(text: &str) -> Result<PlatformConfig, ConfigError> {
    let table = parse_table(text)?;
    let mut problems = Vec::new();
    let mut cfg = PlatformConfig::default();
    // Each section is read on its own so that a type error in one does not hide
    // the problems of the others.
    macro_rules! sections {
        ($($name:ident),*) => {
            for (key, value) in table {
                match key.as_str() {
                    $(stringify!($name) => {
                        if let Some(v) = typed(value, stringify!($name), text, &mut problems) {
                            cfg.$name = v;
                        }
                    })*
                    _ => problems.push(Problem { key, message: "unknown section".into() }),
                }
            }
        };
    }
    sections!(
        platform, robot, lidar, grid, planner, marking, reference, contexts, vlm, camera, clip,
        ros, realtime, record, live, goal
    );
    platform_rules::explain_secret_keys(&mut problems);
    finish(cfg, problems, validate_platform)
}

/// Parses and validates a context catalogue.
pub fn parse_catalogue(text: &str) -> Result<Catalogue, ConfigError> {
    let table = parse_table(text)?;
    let mut problems = Vec::new();
    let mut cat = Catalogue::default();
    for (key, value) in table {
        if key == "context" {
            if let Some(v) = typed(value, "context", text, &mut problems) {
                cat.context = v;
            }
        } else if key == "prompt" {
            if let Some(v) = typed(value, "prompt", text, &mut problems) {
                cat.prompt = v;
            }
        } else {
            problems.push(Problem {
                key,
                message: "unknown key".into(),
            });
        }
    }
    finish(cat, problems, validate_catalogue)
}

/// What kind of config file a text looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A platform file (has none of the catalogue's `[[context]]` tables).
    Platform,
    /// A context catalogue (`[[context]]` tables).
    Catalogue,
    /// A simulator scenario (`config/scenarios/*.toml`: `family`, `start`,
    /// `goal`, `[[region]]`, `[[wall]]` …), which `convoi-sim` parses.
    Scenario,
}

/// The top-level sections of a platform file.
pub const PLATFORM_SECTIONS: [&str; 16] = [
    "platform",
    "robot",
    "lidar",
    "grid",
    "planner",
    "marking",
    "reference",
    "contexts",
    "vlm",
    "camera",
    "clip",
    "ros",
    "realtime",
    "record",
    "live",
    "goal",
];

/// The top-level keys only a scenario file has (`name` and `description`
/// are common to other kinds).
pub const SCENARIO_KEYS: [&str; 15] = [
    "family",
    "start",
    "goal",
    "reference_route",
    "unacceptable",
    "ceiling",
    "region",
    "behaviour",
    "wall",
    "obstacle",
    "walker",
    "group",
    "sign",
    "line",
    "faults",
];

/// Guesses the kind of a config text from its top-level keys; `None` if it
/// is not TOML. `[[context]]` tables make a catalogue; more scenario keys
/// than platform sections a scenario; anything else is read as a platform file.
pub fn file_kind(text: &str) -> Option<FileKind> {
    let table: toml::Table = toml::from_str(text).ok()?;
    let count = |keys: &[&str]| table.keys().filter(|k| keys.contains(&k.as_str())).count();
    Some(if table.contains_key("context") {
        FileKind::Catalogue
    } else if count(&SCENARIO_KEYS) > count(&PLATFORM_SECTIONS) {
        FileKind::Scenario
    } else {
        FileKind::Platform
    })
}

fn parse_table(text: &str) -> Result<toml::Table, ConfigError> {
    toml::from_str::<toml::Table>(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        ConfigError(vec![Problem {
            key: line.map_or("file".into(), |l| format!("line {l}")),
            message: format!("TOML syntax: {}", e.message().trim()),
        }])
    })
}

fn finish<T>(
    value: T,
    mut problems: Vec<Problem>,
    validate: impl Fn(&T) -> Vec<Problem>,
) -> Result<T, ConfigError> {
    problems.extend(validate(&value));
    if problems.is_empty() {
        Ok(value)
    } else {
        Err(ConfigError(problems))
    }
}

/// Reads `value` (the table under `prefix`) as a `T`, recording each unknown key
/// and a type error, both with their full dotted key.
fn typed<T: DeserializeOwned>(
    value: toml::Value,
    prefix: &str,
    text: &str,
    problems: &mut Vec<Problem>,
) -> Option<T> {
    let mut unknown = Vec::new();
    let result: Result<T, _> = {
        let mut record = |path: serde_ignored::Path<'_>| {
            unknown.push(format!("{prefix}{}", ignored_path(&path)));
        };
        serde_path_to_error::deserialize(serde_ignored::Deserializer::new(value, &mut record))
    };
    problems.extend(unknown.into_iter().map(|key| Problem {
        key,
        message: "unknown key".into(),
    }));
    match result {
        Ok(v) => Some(v),
        Err(e) => {
            let mut key = prefix.to_string();
            for seg in e.path().iter() {
                match seg {
                    serde_path_to_error::Segment::Seq { index } => {
                        key.push_str(&format!("[{index}]"))
                    }
                    serde_path_to_error::Segment::Map { key: k } => {
                        key.push('.');
                        key.push_str(k);
                    }
                    _ => {}
                }
            }
            let line = line_of(text, &key)
                .map(|l| format!(" (line {l})"))
                .unwrap_or_default();
            problems.push(Problem {
                message: format!("{}{line}", e.inner().message().trim()),
                key,
            });
            None
        }
    }
}

/// `.a[2].b` for a serde_ignored path.
fn ignored_path(path: &serde_ignored::Path<'_>) -> String {
    use serde_ignored::Path;
    match path {
        Path::Root => String::new(),
        Path::Seq { parent, index } => format!("{}[{index}]", ignored_path(parent)),
        Path::Map { parent, key } => format!("{}.{key}", ignored_path(parent)),
        Path::Some { parent }
        | Path::NewtypeStruct { parent }
        | Path::NewtypeVariant { parent } => ignored_path(parent),
    }
}

/// The line (1-based) where dotted key `table[i].key` or `table.key` is set.
fn line_of(text: &str, dotted: &str) -> Option<usize> {
    let (head, field) = dotted.rsplit_once('.')?;
    let (table, occurrence) = match head.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse::<usize>().ok()?),
        None => (head, 0),
    };
    let mut current = String::new();
    let mut seen: Option<usize> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            current = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if current == table {
                seen = Some(seen.map_or(0, |s| s + 1));
            }
            continue;
        }
        if current == table
            && seen == Some(occurrence)
            && t.split_once('=')
                .is_some_and(|(k, _)| k.trim().trim_matches('"') == field)
        {
            return Some(i + 1);
        }
    }
    None
}

#[cfg(test)]
mod tests;
