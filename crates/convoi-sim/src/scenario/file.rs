//! The scenario file as written: TOML tables read into plain structs, with
//! every unknown key and type error recorded under its dotted key.

use super::{Arrow, BehaviourKind, Family, Terrain, WalkMode};
use crate::error::ScenarioError;
use convoi_core::config::Problem;
use serde::Deserialize;

/// `start = { x, y, yaw_deg }`
#[derive(Debug, Clone, Deserialize)]
pub(crate) struct FileStart {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
}

/// `goal = { x, y }`
#[derive(Debug, Clone, Deserialize)]
pub(crate) struct FilePoint {
    pub x: f64,
    pub y: f64,
}

/// The whole file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileScenario {
    pub name: Option<String>,
    pub family: Option<Family>,
    pub description: String,
    pub start: Option<FileStart>,
    pub goal: Option<FilePoint>,
    pub reference_route: Vec<[f64; 2]>,
    pub unacceptable: Option<Vec<Terrain>>,
    pub ceiling: Option<f64>,
    pub region: Vec<FileRegion>,
    pub behaviour: Vec<FileBehaviour>,
    pub wall: Vec<FileWall>,
    pub obstacle: Vec<FileObstacle>,
    pub walker: Vec<FileWalker>,
    pub group: Vec<FileGroup>,
    pub sign: Vec<FileSign>,
    pub line: Vec<FileLine>,
    pub faults: Vec<String>,
}

/// `[[region]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileRegion {
    pub name: Option<String>,
    pub terrain: Option<Terrain>,
    pub context: Option<String>,
    pub polygon: Vec<[f64; 2]>,
    pub unacceptable: Option<Vec<Terrain>>,
    pub crossing_deg: Option<f64>,
}

/// `[[behaviour]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileBehaviour {
    pub name: Option<String>,
    pub kind: Option<BehaviourKind>,
    pub polygon: Vec<[f64; 2]>,
}

/// `[[wall]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileWall {
    pub points: Vec<[f64; 2]>,
    pub height: Option<f64>,
    pub color: Option<[u8; 3]>,
}

/// `[[obstacle]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileObstacle {
    pub name: Option<String>,
    pub polygon: Vec<[f64; 2]>,
    pub height: Option<f64>,
    pub color: Option<[u8; 3]>,
    pub stripes: bool,
}

/// `[[walker]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileWalker {
    pub path: Vec<[f64; 2]>,
    pub speed: Option<f64>,
    pub mode: WalkMode,
    pub start_delay: f64,
    pub radius: Option<f64>,
    pub height: Option<f64>,
    pub color: Option<[u8; 3]>,
    pub stop_for_robot: Option<bool>,
}

/// `[[group]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileGroup {
    pub members: Vec<[f64; 2]>,
    pub radius: Option<f64>,
    pub height: Option<f64>,
}

/// `[[sign]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileSign {
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub facing_deg: Option<f64>,
    pub arrow: Option<Arrow>,
    pub width: Option<f64>,
    pub height: Option<f64>,
    pub bottom: Option<f64>,
}

/// `[[line]]`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct FileLine {
    pub points: Vec<[f64; 2]>,
    pub width: Option<f64>,
    pub color: Option<[u8; 3]>,
    pub dash: f64,
    pub gap: Option<f64>,
}

/// Reads the text into a [`FileScenario`], or every syntax, type and unknown-key problem.
pub(crate) fn parse(text: &str) -> Result<FileScenario, ScenarioError> {
    let table: toml::Table = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        ScenarioError::invalid(vec![Problem {
            key: line.map_or("file".into(), |l| format!("line {l}")),
            message: format!("TOML syntax: {}", e.message().trim()),
        }])
    })?;
    let mut unknown = Vec::new();
    let result: Result<FileScenario, _> = {
        let mut record = |path: serde_ignored::Path<'_>| unknown.push(dotted(&path));
        serde_path_to_error::deserialize(serde_ignored::Deserializer::new(
            toml::Value::Table(table),
            &mut record,
        ))
    };
    let mut problems: Vec<Problem> = unknown
        .into_iter()
        .map(|key| Problem {
            key,
            message: "unknown key".into(),
        })
        .collect();
    match result {
        Ok(raw) if problems.is_empty() => Ok(raw),
        Ok(_) => Err(ScenarioError::invalid(problems)),
        Err(e) => {
            let mut key = String::new();
            for seg in e.path().iter() {
                match seg {
                    serde_path_to_error::Segment::Seq { index } => {
                        key.push_str(&format!("[{index}]"))
                    }
                    serde_path_to_error::Segment::Map { key: k } => {
                        if !key.is_empty() {
                            key.push('.');
                        }
                        key.push_str(k);
                    }
                    _ => {}
                }
            }
            problems.push(Problem {
                key: if key.is_empty() { "file".into() } else { key },
                message: e.inner().message().trim().to_string(),
            });
            Err(ScenarioError::invalid(problems))
        }
    }
}

/// `a[2].b` for a serde_ignored path.
fn dotted(path: &serde_ignored::Path<'_>) -> String {
    use serde_ignored::Path;
    match path {
        Path::Root => String::new(),
        Path::Seq { parent, index } => format!("{}[{index}]", dotted(parent)),
        Path::Map { parent, key } => {
            let head = dotted(parent);
            if head.is_empty() {
                key.clone()
            } else {
                format!("{head}.{key}")
            }
        }
        Path::Some { parent }
        | Path::NewtypeStruct { parent }
        | Path::NewtypeVariant { parent } => dotted(parent),
    }
}
