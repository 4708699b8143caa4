//! What decides the mode `convoi run` drives in
//! ([`Mode::choose`](super::daemon::Mode::choose)): CoNVOI needs a usable
//! VLM, a camera and CLIP; without any of them it is plain DWA, and the
//! note says why. The daemon and `convoi check-config` both ask these
//! functions, so the file check names the mode the daemon will take.

use crate::pipeline::clip_perception::ClipPerception;
use convoi_core::config::{Catalogue, ClipSection, ImageTransport, RosSection, VlmSection};
use convoi_vlm::{SetupError, VlmClient};
use std::fmt;
use std::path::Path;

/// Why the VLM cannot be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NoVlm {
    /// `[vlm]` lists no provider.
    NoProvider,
    /// A provider is listed but cannot be set up (no key found, a bad key
    /// source, no HTTP client).
    Setup(SetupError),
}

impl NoVlm {
    /// Whether the only thing missing is the API key, which the running
    /// service may find where this process does not (a systemd credential).
    pub fn is_key_not_found(&self) -> bool {
        matches!(self, NoVlm::Setup(SetupError::KeyNotFound { .. }))
    }
}

impl fmt::Display for NoVlm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoVlm::NoProvider => f.write_str("no [[vlm.provider]] is configured"),
            NoVlm::Setup(e) => write!(f, "the VLM cannot be used: {e}"),
        }
    }
}

/// The VLM client of `[vlm]` (its keys looked up now), or why there is none.
pub fn vlm_client(vlm: &VlmSection) -> Result<VlmClient, NoVlm> {
    if vlm.provider.is_empty() {
        return Err(NoVlm::NoProvider);
    }
    VlmClient::from_config(vlm).map_err(NoVlm::Setup)
}

/// `Ok` when `[ros]` subscribes a camera; otherwise why not.
pub fn camera(ros: &RosSection) -> Result<(), String> {
    match ros.image_transport {
        ImageTransport::None => Err("ros.image_transport = \"none\": no camera".to_string()),
        ImageTransport::Raw | ImageTransport::Compressed => Ok(()),
    }
}

/// CLIP of `[clip]` (model paths relative to `base`), loaded and with the
/// catalogue's prompts embedded; otherwise why not (the note).
pub fn clip(
    section: &ClipSection,
    base: &Path,
    catalogue: &Catalogue,
) -> Result<ClipPerception, String> {
    match ClipPerception::load(section, base, catalogue) {
        Ok(Some(clip)) => Ok(clip),
        Ok(None) => {
            Err("no [clip] model is configured (CoNVOI needs CLIP for the context)".to_string())
        }
        Err(e) => Err(format!("[clip] cannot be used: {e}")),
    }
}

/// The note for CLIP loaded.
pub fn clip_note(clip: &ClipPerception) -> String {
    format!("context detection: CLIP ({})", clip.models())
}

#[cfg(test)]
mod tests {
    use super::*;
    use convoi_core::config::VlmProviderEntry;

    #[test]
    fn a_missing_vlm_says_why_and_only_a_missing_key_can_come_later() {
        let none = NoVlm::NoProvider;
        assert_eq!(none.to_string(), "no [[vlm.provider]] is configured");
        assert!(!none.is_key_not_found());
        let mut vlm = VlmSection::default();
        assert_eq!(vlm_client(&vlm).err(), Some(NoVlm::NoProvider));
        vlm.provider.push(VlmProviderEntry {
            model: "m".into(),
            api_key_env: Some("CONVOI_MODE_TEST_NO_SUCH_VARIABLE".into()),
            ..VlmProviderEntry::default()
        });
        let Err(e) = vlm_client(&vlm) else {
            panic!("a client without its key");
        };
        assert!(e.is_key_not_found(), "{e}");
        assert!(
            e.to_string()
                .starts_with("the VLM cannot be used: vlm.provider[0]: no API key found"),
            "{e}"
        );
    }

    #[test]
    fn no_camera_and_no_clip_model_say_so() {
        let mut ros = RosSection::default();
        assert!(camera(&ros).is_ok());
        ros.image_transport = ImageTransport::None;
        assert_eq!(
            camera(&ros).unwrap_err(),
            "ros.image_transport = \"none\": no camera"
        );
        let e = clip(
            &ClipSection::default(),
            Path::new("."),
            &Catalogue::default(),
        )
        .unwrap_err();
        assert!(e.starts_with("no [clip] model is configured"), "{e}");
    }
}
