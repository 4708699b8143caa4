//! The daemon's first state, [`Configured`]: everything `convoi run` needs,
//! loaded, resolved and checked before DDS is opened (see
//! [`daemon`](super::daemon)).

use super::daemon_errors::ConfigureError;
use super::mode;
use super::preflight;
use crate::pipeline::live_view;
use convoi_core::config::{Catalogue, LoadedConfig, PlatformConfig, RecordSection};
use convoi_ros::node::domain_from_env;
use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What `convoi run` was given: the platform file as loaded, and the
/// command line's options.
#[derive(Debug)]
pub struct Setup {
    /// The platform file and its catalogue (relative model paths resolve
    /// against the platform file's directory).
    pub config: LoadedConfig,
    /// `--record`: the recording directory, over `record.directory`.
    pub record: Option<PathBuf>,
    /// `--exit-after`: stop by itself after this many seconds.
    pub exit_after: Option<f64>,
    /// `--stats-out`: where to write the timing figures at exit.
    pub stats_out: Option<PathBuf>,
}

/// The daemon configured: nothing of DDS is open yet (the live view's port,
/// if any, is bound).
pub struct Configured {
    pub(super) platform: PlatformConfig,
    pub(super) catalogue: Catalogue,
    /// The platform file's directory.
    pub(super) base: PathBuf,
    pub(super) domain: u16,
    pub(super) interfaces: Vec<IpAddr>,
    pub(super) vlm: Option<convoi_vlm::VlmClient>,
    /// Why the mode will be what it is.
    pub(super) notes: Vec<String>,
    pub(super) record_dir: Option<PathBuf>,
    pub(super) live: Option<Arc<convoi_live::LiveServer>>,
    pub(super) exit_after: Option<f64>,
    pub(super) stats_out: Option<PathBuf>,
}

impl Configured {
    /// Resolves and checks everything `setup` names; logs `configured: …`.
    pub fn new(setup: Setup) -> Result<Configured, ConfigureError> {
        let Setup {
            config:
                LoadedConfig {
                    path: config_path,
                    platform,
                    catalogue,
                    catalogue_path,
                },
            record,
            exit_after,
            stats_out,
        } = setup;
        let base = config_path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .to_path_buf();
        let (domain, from) = domain_from_env(platform.ros.domain_id)?;
        let interfaces = platform
            .ros
            .interface_addrs()
            .map_err(ConfigureError::Interfaces)?;
        let missing = preflight::interfaces_not_on_host(&platform.ros);
        if !missing.is_empty() {
            return Err(ConfigureError::NotOnHost(missing.join("; ")));
        }
        let record_dir = record_directory(record, &platform.record)?;
        let mut notes = Vec::new();
        let vlm = match mode::vlm_client(&platform.vlm) {
            Ok(c) => Some(c),
            Err(why) => {
                notes.push(why.to_string());
                None
            }
        };
        if vlm.is_none() && platform.vlm.required {
            return Err(ConfigureError::VlmRequired(
                notes
                    .last()
                    .map_or("no VLM is usable", |s| s.as_str())
                    .to_string(),
            ));
        }
        if let Err(why) = mode::camera(&platform.ros) {
            notes.push(why);
        }
        // The reference task needs a usable camera model even when unused.
        platform
            .camera
            .homography()
            .map_err(ConfigureError::Camera)?;
        // Last: the live view's port (a port taken is a configuration error too).
        let live = match platform.live.address() {
            Some(addr) => Some(
                live_view::start(addr, super::live_goals::live_options(&platform))
                    .map_err(|source| ConfigureError::Live { addr, source })?,
            ),
            None => None,
        };
        tracing::info!(
            config = %config_path.display(),
            domain,
            domain_from = from,
            "configured: platform {}, catalogue {}",
            platform.platform.name,
            catalogue_path.display()
        );
        Ok(Configured {
            platform,
            catalogue,
            base,
            domain,
            interfaces,
            vlm,
            notes,
            record_dir,
            live,
            exit_after,
            stats_out,
        })
    }
}

/// Where to record (`--record` over `record.directory`), checked to be a
/// directory files can be created in.
fn record_directory(
    record: Option<PathBuf>,
    section: &RecordSection,
) -> Result<Option<PathBuf>, ConfigureError> {
    let (key, dir) = match (record, section.directory.is_empty()) {
        (Some(dir), _) => ("--record", dir),
        (None, false) => ("record.directory", PathBuf::from(&section.directory)),
        (None, true) => return Ok(None),
    };
    preflight::record_directory(key, &dir).map_err(ConfigureError::RecordDirectory)?;
    Ok(Some(dir))
}
