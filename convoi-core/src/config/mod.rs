//! Configuration: the platform TOML and the context catalogue, parsed and
//! validated with every problem reported at once, each naming its key.
//!
//! Unknown keys are rejected (all of them are listed, not just the first);
//! type errors name the key and line; value checks name the key, the value
//! and the allowed range. Parsing is pure: the caller reads the file.

mod catalogue;
mod platform;
mod platform_rules;
mod validate;

pub use catalogue::{Catalogue, Context, validate_catalogue};
pub use platform::{
    ContextsSection, Environment, GridSection, LidarSection, MarkingSection, PlannerSection,
    PlatformConfig, PlatformSection, ReferenceSection, RobotSection,
};
pub use platform_rules::validate_platform;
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
    parse_with(text, validate_platform)
}

/// Parses and validates a context catalogue.
pub fn parse_catalogue(text: &str) -> Result<Catalogue, ConfigError> {
    parse_with(text, validate_catalogue)
}

/// What kind of config file a text looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A platform file (has none of the catalogue's `[[context]]` tables).
    Platform,
    /// A context catalogue (`[[context]]` tables).
    Catalogue,
}

/// Guesses the kind of a config text from its top-level tables; `None` if it is not TOML.
pub fn file_kind(text: &str) -> Option<FileKind> {
    let table: toml::Table = toml::from_str(text).ok()?;
    Some(if table.contains_key("context") {
        FileKind::Catalogue
    } else {
        FileKind::Platform
    })
}

fn parse_with<T: DeserializeOwned>(
    text: &str,
    validate: impl Fn(&T) -> Vec<Problem>,
) -> Result<T, ConfigError> {
    let mut problems = Vec::new();
    let de = match toml::Deserializer::parse(text) {
        Ok(de) => de,
        Err(e) => return Err(ConfigError(vec![toml_problem(text, &e)])),
    };
    let mut unknown = Vec::new();
    let parsed: Result<T, _> =
        serde_ignored::deserialize(de, |path| unknown.push(path.to_string()));
    problems.extend(unknown.into_iter().map(|key| Problem {
        key,
        message: "unknown key".into(),
    }));
    match parsed {
        Ok(value) => {
            problems.extend(validate(&value));
            if problems.is_empty() {
                Ok(value)
            } else {
                Err(ConfigError(problems))
            }
        }
        Err(e) => {
            problems.push(toml_problem(text, &e));
            Err(ConfigError(problems))
        }
    }
}

/// A TOML syntax or type error as a problem keyed by the dotted key at its position.
fn toml_problem(text: &str, e: &toml::de::Error) -> Problem {
    let (key, line) = match e.span() {
        Some(span) => key_at(text, span.start),
        None => (String::new(), 0),
    };
    let key = if key.is_empty() {
        if line > 0 {
            format!("line {line}")
        } else {
            "file".into()
        }
    } else {
        key
    };
    let where_ = if line > 0 {
        format!(" (line {line})")
    } else {
        String::new()
    };
    Problem {
        key,
        message: format!("{}{where_}", e.message().trim()),
    }
}

/// The dotted key defined on the line holding byte `offset`, and that line's number (1-based).
fn key_at(text: &str, offset: usize) -> (String, usize) {
    let offset = offset.min(text.len());
    let line_no = text[..offset].matches('\n').count() + 1;
    let mut table = String::new();
    let mut key = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
        if i + 1 == line_no {
            if let Some((k, _)) = t.split_once('=') {
                key = k.trim().trim_matches('"').to_string();
            }
            break;
        }
    }
    let dotted = match (table.is_empty(), key.is_empty()) {
        (_, true) => table,
        (true, false) => key,
        (false, false) => format!("{table}.{key}"),
    };
    (dotted, line_no)
}

#[cfg(test)]
mod tests;
