//! A platform file and the context catalogue it names, as read from disk
//! (the reading is the binary's; this is what it hands on).

use super::{Catalogue, PlatformConfig};
use std::path::PathBuf;

/// A validated platform file and its catalogue, with where each was read from.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    /// Where the platform file was read from (relative paths in it resolve
    /// against its directory).
    pub path: PathBuf,
    /// The platform config.
    pub platform: PlatformConfig,
    /// Its context catalogue.
    pub catalogue: Catalogue,
    /// Where the catalogue was read from.
    pub catalogue_path: PathBuf,
}
