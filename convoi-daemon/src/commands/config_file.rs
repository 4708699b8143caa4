//! Loading a platform file and its context catalogue, with the file names in
//! every error.

use super::bounded_read;
use anyhow::{Context, Result};
use convoi_core::config::{parse_catalogue, parse_platform};
use std::path::Path;

/// A validated platform file and the catalogue it names.
pub type Loaded = convoi_core::config::LoadedConfig;

/// Reads and validates `path` and its catalogue (relative to the platform file).
pub fn load(path: &Path) -> Result<Loaded> {
    let text = bounded_read::read_text(path, bounded_read::CONFIG_BYTES, "platform file")?;
    let platform = parse_platform(&text)
        .with_context(|| format!("{} is not a valid platform config", path.display()))?;
    let catalogue_path = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&platform.contexts.catalogue);
    let text = bounded_read::read_text(
        &catalogue_path,
        bounded_read::CATALOGUE_BYTES,
        "context catalogue",
    )
    .with_context(|| format!("contexts.catalogue in {}", path.display()))?;
    let catalogue = parse_catalogue(&text).with_context(|| {
        format!(
            "{} is not a valid context catalogue",
            catalogue_path.display()
        )
    })?;
    Ok(Loaded {
        path: path.to_path_buf(),
        platform,
        catalogue,
        catalogue_path,
    })
}
