//! `models/models.toml`: what can be downloaded, from where, with which size
//! and sha256.
//!
//! ```toml
//! [[model]]
//! name = "clip-vit-b32-vision"   # file name: NAME.onnx
//! role = "vision"                # vision | text | combined
//! url = "https://…/model.onnx"
//! size = 351686194               # bytes; 0 or absent: not known
//! sha256 = "c68d3d…"             # 64 hex digits; "" or absent: not known (refused without --allow-unverified)
//! ```

use crate::error::ModelsError;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// What a model file is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// A CLIP vision model (`pixel_values` → `image_embeds`).
    Vision,
    /// A CLIP text model (`input_ids`[, `attention_mask`] → `text_embeds`).
    Text,
    /// A combined CLIP model (both towers in one file).
    Combined,
}

impl Role {
    /// The role as written in the manifest.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Vision => "vision",
            Role::Text => "text",
            Role::Combined => "combined",
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One downloadable model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelEntry {
    /// The entry's name; the file is `NAME.onnx`.
    pub name: String,
    /// What the model is for.
    pub role: Role,
    /// Where to download it (http or https).
    pub url: String,
    /// The size in bytes, if known.
    pub size: Option<u64>,
    /// The sha256 (64 lower-case hex digits), if known.
    pub sha256: Option<String>,
}

impl ModelEntry {
    /// The file name in the download directory.
    pub fn file_name(&self) -> String {
        format!("{}.onnx", self.name)
    }

    /// The file in `dir`.
    pub fn path_in(&self, dir: &Path) -> PathBuf {
        dir.join(self.file_name())
    }

    /// The partial download in `dir`.
    pub fn part_path_in(&self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.part", self.file_name()))
    }
}

/// The parsed manifest.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The file it was read from.
    pub path: PathBuf,
    /// The entries, in file order.
    pub models: Vec<ModelEntry>,
    /// Keys this crate does not know, as dotted paths (`model[1].sha265`); they are ignored.
    pub unknown_keys: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct RawManifest {
    #[serde(default)]
    model: Vec<RawEntry>,
}

#[derive(Debug, Deserialize)]
struct RawEntry {
    name: String,
    role: Role,
    url: String,
    #[serde(default)]
    size: u64,
    #[serde(default)]
    sha256: String,
}

/// `.a[2].b` for a serde_ignored path.
fn dotted(path: &serde_ignored::Path<'_>) -> String {
    use serde_ignored::Path as P;
    match path {
        P::Root => String::new(),
        P::Seq { parent, index } => format!("{}[{index}]", dotted(parent)),
        P::Map { parent, key } => {
            let head = dotted(parent);
            if head.is_empty() {
                key.clone()
            } else {
                format!("{head}.{key}")
            }
        }
        P::Some { parent } | P::NewtypeStruct { parent } | P::NewtypeVariant { parent } => {
            dotted(parent)
        }
    }
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

impl Manifest {
    /// Read and check the manifest at `path`.
    pub fn load(path: &Path) -> Result<Self, ModelsError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse and check manifest text (`path` is for messages and [`Manifest::path`]).
    pub fn parse(text: &str, path: &Path) -> Result<Self, ModelsError> {
        let err = |message: String| ModelsError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        let value: toml::Value = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        let mut unknown_keys = Vec::new();
        let raw: RawManifest = serde_ignored::deserialize(value, |p| unknown_keys.push(dotted(&p)))
            .map_err(|e| err(e.to_string()))?;
        let mut models: Vec<ModelEntry> = Vec::with_capacity(raw.model.len());
        for (i, e) in raw.model.into_iter().enumerate() {
            let at = format!("model[{i}] ({:?})", e.name);
            if !valid_name(&e.name) {
                return Err(err(format!(
                    "{at}: name must be letters, digits, '-', '_' or '.', not starting with '.'"
                )));
            }
            if models.iter().any(|m| m.name == e.name) {
                return Err(err(format!("{at}: the name is used twice")));
            }
            if !(e.url.starts_with("https://") || e.url.starts_with("http://")) {
                return Err(err(format!(
                    "{at}: url must start with https:// or http://"
                )));
            }
            let sha = e.sha256.trim().to_ascii_lowercase();
            let sha256 = if sha.is_empty() {
                None
            } else if sha.len() == 64 && sha.chars().all(|c| c.is_ascii_hexdigit()) {
                Some(sha)
            } else {
                return Err(err(format!(
                    "{at}: sha256 must be 64 hex digits, or empty when not known (got {:?})",
                    e.sha256
                )));
            };
            models.push(ModelEntry {
                name: e.name,
                role: e.role,
                url: e.url,
                size: (e.size > 0).then_some(e.size),
                sha256,
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            models,
            unknown_keys,
        })
    }

    /// The entries named in `names` (in that order), or all entries if `names` is empty.
    pub fn select(&self, names: &[String]) -> Result<Vec<&ModelEntry>, ModelsError> {
        if names.is_empty() {
            return Ok(self.models.iter().collect());
        }
        names
            .iter()
            .map(|n| {
                self.models
                    .iter()
                    .find(|m| &m.name == n)
                    .ok_or_else(|| ModelsError::UnknownModel {
                        name: n.clone(),
                        known: self
                            .models
                            .iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Manifest, ModelsError> {
        Manifest::parse(text, Path::new("m.toml"))
    }

    #[test]
    fn entries_and_unknown_keys() {
        let m = parse(
            r#"
            comment = "x"
            [[model]]
            name = "a"
            role = "vision"
            url = "https://example.invalid/a.onnx"
            size = 10
            sha256 = "C68D3D9A200DDD2A8C8A5510B576D4C94D1AE383BF8B36DD8C084F94E1FB4D63"
            sha265 = "typo"
            [[model]]
            name = "b"
            role = "combined"
            url = "http://example.invalid/b.onnx"
            "#,
        )
        .unwrap();
        assert_eq!(m.models.len(), 2);
        assert_eq!(m.models[0].size, Some(10));
        assert_eq!(
            m.models[0].sha256.as_deref(),
            Some("c68d3d9a200ddd2a8c8a5510b576d4c94d1ae383bf8b36dd8c084f94e1fb4d63")
        );
        assert_eq!(m.models[1].size, None);
        assert_eq!(m.models[1].sha256, None);
        assert_eq!(m.unknown_keys, vec!["comment", "model[0].sha265"]);
        assert_eq!(
            m.models[0].part_path_in(Path::new("d")),
            Path::new("d/a.onnx.part")
        );
    }

    #[test]
    fn bad_entries_are_refused() {
        let entry = |name: &str, url: &str, sha: &str| {
            format!(
                "[[model]]\nname = {name:?}\nrole = \"text\"\nurl = {url:?}\nsha256 = {sha:?}\n"
            )
        };
        for (text, needle) in [
            (entry("../x", "https://h/x", ""), "name must be"),
            (entry("x", "ftp://h/x", ""), "url must start"),
            (entry("x", "https://h/x", "TODO"), "64 hex digits"),
            (
                entry("x", "https://h/x", "") + &entry("x", "https://h/y", ""),
                "used twice",
            ),
            (
                "[[model]]\nname = \"x\"\nrole = \"audio\"\nurl = \"https://h\"\n".into(),
                "audio",
            ),
        ] {
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("m.toml"), "{e}");
        }
    }

    #[test]
    fn selection_by_name() {
        let m = parse(
            "[[model]]\nname = \"a\"\nrole = \"text\"\nurl = \"https://h/a\"\n[[model]]\nname = \"b\"\nrole = \"text\"\nurl = \"https://h/b\"\n",
        )
        .unwrap();
        assert_eq!(m.select(&[]).unwrap().len(), 2);
        assert_eq!(m.select(&["b".into()]).unwrap()[0].name, "b");
        let e = m.select(&["c".into()]).unwrap_err().to_string();
        assert!(e.contains("\"c\"") && e.contains("a, b"), "{e}");
    }

    #[test]
    fn the_shipped_manifest_parses_without_unknown_keys() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/models.toml"
        ));
        let m = Manifest::load(path).unwrap();
        assert!(m.unknown_keys.is_empty(), "{:?}", m.unknown_keys);
        assert!(!m.models.is_empty());
        for e in &m.models {
            assert!(e.url.starts_with("https://huggingface.co/"), "{e:?}");
        }
    }
}
