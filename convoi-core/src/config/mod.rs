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
    let read = read_platform(text);
    match read.config {
        Some(cfg) if read.problems.is_empty() => Ok(cfg),
        _ => Err(ConfigError(read.problems)),
    }
}

/// A platform file read as far as it can be ([`read_platform`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReadPlatform {
    /// The config, each key that could not be read left at its default;
    /// `None` when the text is not TOML at all.
    pub config: Option<PlatformConfig>,
    /// Every problem: TOML syntax (which stops the reading), unknown
    /// sections and keys, type errors, values and the rules between keys.
    pub problems: Vec<Problem>,
    /// The dotted keys whose values had the wrong type (their defaults
    /// stand in `config`).
    pub unreadable: Vec<String>,
}

/// Reads and validates a platform file, collecting every problem: each
/// section is read on its own and a key of the wrong type is set aside (and
/// named) so that the rest of its section is still read and checked. Only a
/// TOML syntax error stops the reading (the text after it is not TOML).
pub fn read_platform(text: &str) -> ReadPlatform {
    let table = match parse_table(text) {
        Ok(t) => t,
        Err(e) => {
            return ReadPlatform {
                config: None,
                problems: e.0,
                unreadable: Vec::new(),
            };
        }
    };
    let mut problems = Vec::new();
    let mut unreadable = Vec::new();
    let mut cfg = PlatformConfig::default();
    macro_rules! sections {
        ($($name:ident),*) => {
            for (key, value) in table {
                match key.as_str() {
                    $(stringify!($name) => {
                        if let Some(v) = typed(value, stringify!($name), text, &mut problems, &mut unreadable) {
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
    // A key read as its default says nothing about the value written.
    problems.extend(
        validate_platform(&cfg)
            .into_iter()
            .filter(|p| !unreadable.contains(&p.key)),
    );
    ReadPlatform {
        config: Some(cfg),
        problems,
        unreadable,
    }
}

/// Parses and validates a context catalogue.
pub fn parse_catalogue(text: &str) -> Result<Catalogue, ConfigError> {
    let table = parse_table(text)?;
    let mut problems = Vec::new();
    let mut unreadable = Vec::new();
    let mut cat = Catalogue::default();
    for (key, value) in table {
        if key == "context" {
            if let Some(v) = typed(value, "context", text, &mut problems, &mut unreadable) {
                cat.context = v;
            }
        } else if key == "prompt" {
            if let Some(v) = typed(value, "prompt", text, &mut problems, &mut unreadable) {
                cat.prompt = v;
            }
        } else {
            problems.push(Problem {
                key,
                message: "unknown key".into(),
            });
        }
    }
    problems.extend(
        validate_catalogue(&cat)
            .into_iter()
            .filter(|p| !unreadable.contains(&p.key)),
    );
    if problems.is_empty() {
        Ok(cat)
    } else {
        Err(ConfigError(problems))
    }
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

/// Most keys of one section set aside for their type before the rest is
/// given up (a bound on the retries; no real file comes near it).
const MAX_TYPE_ERRORS: usize = 256;

/// Reads `value` (the table under `prefix`) as a `T`, recording each unknown
/// key and each type error, all with their full dotted key. A key of the
/// wrong type is named, taken out (its default stands) and the section read
/// again, so one bad key does not hide the others; its dotted key goes into
/// `unreadable`. `None` only when the section itself cannot be read.
fn typed<T: DeserializeOwned>(
    mut value: toml::Value,
    prefix: &str,
    text: &str,
    problems: &mut Vec<Problem>,
    unreadable: &mut Vec<String>,
) -> Option<T> {
    let mut unknown: Vec<String> = Vec::new();
    for _ in 0..MAX_TYPE_ERRORS {
        let result: Result<T, _> = {
            let mut record = |path: serde_ignored::Path<'_>| {
                let key = format!("{prefix}{}", ignored_path(&path));
                if !unknown.contains(&key) {
                    unknown.push(key);
                }
            };
            serde_path_to_error::deserialize(serde_ignored::Deserializer::new(
                value.clone(),
                &mut record,
            ))
        };
        let e = match result {
            Ok(v) => {
                problems.extend(unknown_problems(unknown));
                return Some(v);
            }
            Err(e) => e,
        };
        let mut key = prefix.to_string();
        for seg in e.path().iter() {
            match seg {
                serde_path_to_error::Segment::Seq { index } => key.push_str(&format!("[{index}]")),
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
            key: key.clone(),
        });
        unreadable.push(key);
        if !remove_at(&mut value, e.path()) {
            break;
        }
    }
    problems.extend(unknown_problems(unknown));
    None
}

fn unknown_problems(keys: Vec<String>) -> impl Iterator<Item = Problem> {
    keys.into_iter().map(|key| Problem {
        key,
        message: "unknown key".into(),
    })
}

/// Takes out of `value` the key of the deepest table on `path` (a wrong
/// element of an array takes its whole array with it). `false` if there is
/// none: the error is the section's own.
fn remove_at(value: &mut toml::Value, path: &serde_path_to_error::Path) -> bool {
    use serde_path_to_error::Segment;
    let segments: Vec<&Segment> = path.iter().collect();
    let Some(last_map) = segments
        .iter()
        .rposition(|s| matches!(s, Segment::Map { .. }))
    else {
        return false;
    };
    let mut at = value;
    for seg in &segments[..last_map] {
        let next = match (seg, at) {
            (Segment::Map { key }, toml::Value::Table(t)) => t.get_mut(key.as_str()),
            (Segment::Seq { index }, toml::Value::Array(a)) => a.get_mut(*index),
            _ => None,
        };
        match next {
            Some(v) => at = v,
            None => return false,
        }
    }
    match (segments[last_map], at) {
        (Segment::Map { key }, toml::Value::Table(t)) => t.remove(key.as_str()).is_some(),
        _ => false,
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
