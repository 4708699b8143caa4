//! `convoi check-config [--strict] FILE…`

use super::bounded_read;
use convoi_core::config::{
    Catalogue, FileKind, ImageTransport, PLATFORM_SECTIONS, PlatformConfig, file_kind,
    parse_catalogue, read_platform,
};
use convoi_daemon::robot::daemon::Mode;
use convoi_daemon::robot::{mode, preflight};
use convoi_sim::Scenario;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi check-config`.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// Platform TOML files, context catalogues or simulator scenarios (the
    /// kind is recognised from the content).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Fail (exit 1) on a platform file that can only run as plain DWA (no
    /// VLM provider, no camera, no CLIP model or one that cannot be loaded).
    /// A VLM key this process cannot see does not fail it: the service may
    /// read it from its systemd credential.
    #[arg(long)]
    pub strict: bool,
}

/// What checking one file found.
struct Checked {
    /// What it was read as, for the first line (`None`: a platform file or a
    /// catalogue, as before; `Some`: the kind people may not expect).
    kind: Option<String>,
    /// Every problem, as printable lines.
    problems: Vec<String>,
    /// A line saying what was expected, when the problems suggest another kind of file.
    hint: Option<String>,
    /// A valid platform file: the mode it runs in.
    mode: Option<ModeFound>,
}

impl Checked {
    fn problems(problems: Vec<String>) -> Self {
        Self {
            kind: None,
            problems,
            hint: None,
            mode: None,
        }
    }
}

/// The mode a valid platform file runs in, as `convoi run` decides it.
struct ModeFound {
    mode: Mode,
    /// CoNVOI once the VLM's key is found: the key is all that is missing
    /// here (the service may read it from its credential).
    needs_key: bool,
    /// What each part is, or why it is missing, one line each.
    lines: Vec<String>,
}

impl ModeFound {
    fn headline(&self) -> &'static str {
        match (self.mode, self.needs_key) {
            (Mode::Convoi, _) => "runs CoNVOI",
            (Mode::Dwa, true) => "runs CoNVOI once the VLM's key is found, plain DWA without it",
            (Mode::Dwa, false) => "runs as plain DWA",
        }
    }

    /// Whether `--strict` fails the file: only plain DWA is possible.
    fn dwa_only(&self) -> bool {
        self.mode == Mode::Dwa && !self.needs_key
    }
}

/// Checks each file; a platform file's catalogue is checked with it.
pub fn run(args: &CheckConfigArgs) -> ExitCode {
    let mut failed = false;
    for file in &args.files {
        let checked = check_file(file);
        let kind = checked.kind.map(|k| format!(" ({k})")).unwrap_or_default();
        if checked.problems.is_empty() {
            match &checked.mode {
                Some(m) => println!("{}: ok{kind}, {}", file.display(), m.headline()),
                None => println!("{}: ok{kind}", file.display()),
            }
            if let Some(m) = &checked.mode {
                for line in &m.lines {
                    println!("  {line}");
                }
                if args.strict && m.dwa_only() {
                    failed = true;
                    println!("  --strict: it can only run as plain DWA");
                }
            }
        } else {
            failed = true;
            println!(
                "{}{kind}: {} problem(s)",
                file.display(),
                checked.problems.len()
            );
            for p in checked.problems {
                println!("  {p}");
            }
            if let Some(hint) = checked.hint {
                println!("  {hint}");
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Every problem with one file.
fn check_file(path: &Path) -> Checked {
    let text = match bounded_read::read_text(path, bounded_read::CONFIG_BYTES, "config file") {
        Ok(t) => t,
        Err(e) => return Checked::problems(vec![e.to_string()]),
    };
    match file_kind(&text) {
        Some(FileKind::Scenario) => check_scenario(&text),
        Some(FileKind::Catalogue) => Checked::problems(match parse_catalogue(&text) {
            Ok(_) => vec![],
            Err(e) => e.problems().iter().map(|p| p.to_string()).collect(),
        }),
        Some(FileKind::Platform) | None => check_platform(path, &text),
    }
}

/// A simulator scenario, validated by the simulator's own parser.
fn check_scenario(text: &str) -> Checked {
    match Scenario::from_toml(text) {
        Ok(s) => Checked {
            kind: Some(format!(
                "scenario file: {}, {} family",
                s.name(),
                s.family()
            )),
            ..Checked::problems(vec![])
        },
        Err(e) => Checked {
            kind: Some("scenario file".into()),
            ..Checked::problems(match e.problems() {
                [] => vec![e.to_string()],
                problems => problems.iter().map(|p| p.to_string()).collect(),
            })
        },
    }
}

/// A platform file, the catalogue it names and what this host must give
/// it, all checked in one pass; for a valid file, the mode it runs in.
fn check_platform(path: &Path, text: &str) -> Checked {
    let read = read_platform(text);
    let mut problems: Vec<String> = read.problems.iter().map(|p| p.to_string()).collect();
    // Nothing in it is a platform section: say what was expected.
    let hint = (!read.problems.is_empty()
        && read.problems.iter().all(|p| p.message == "unknown section"))
    .then(|| {
        format!(
            "read as a platform file, whose sections are {}; a context catalogue has \
             [[context]] tables, a scenario file family, start, goal and [[region]] / \
             [[wall]] tables",
            PLATFORM_SECTIONS.join(", ")
        )
    });
    let Some(cfg) = read.config else {
        // Not TOML: nothing more can be read.
        return Checked {
            hint,
            ..Checked::problems(problems)
        };
    };
    let named = |key: &str| {
        read.problems.iter().any(|p| {
            p.key == key
                || p.key.starts_with(&format!("{key}."))
                || p.key.starts_with(&format!("{key}["))
        })
    };
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    let catalogue = if named("contexts.catalogue") {
        None
    } else {
        check_catalogue(base, &cfg, &mut problems)
    };
    // DDS pinned to an address this host does not have would run deaf.
    if !named("ros.interfaces") {
        problems.extend(preflight::interfaces_not_on_host(&cfg.ros));
    }
    // `convoi run` builds the ground homography before it starts.
    if !named("camera")
        && let Err(e) = cfg.camera.homography()
    {
        problems.push(format!("camera: {e}"));
    }
    let mode = match catalogue {
        Some(catalogue) if problems.is_empty() => Some(find_mode(base, &cfg, &catalogue)),
        _ => None,
    };
    Checked {
        hint,
        mode,
        ..Checked::problems(problems)
    }
}

/// The catalogue `cfg` names (relative to `base`), if it reads; its problems otherwise.
fn check_catalogue(
    base: &Path,
    cfg: &PlatformConfig,
    problems: &mut Vec<String>,
) -> Option<Catalogue> {
    let cat = base.join(&cfg.contexts.catalogue);
    match bounded_read::read_text(&cat, bounded_read::CATALOGUE_BYTES, "context catalogue") {
        Ok(t) => match parse_catalogue(&t) {
            Ok(c) => Some(c),
            Err(e) => {
                problems.extend(
                    e.problems()
                        .iter()
                        .map(|p| format!("contexts.catalogue ({}): {p}", cat.display())),
                );
                None
            }
        },
        Err(e) => {
            problems.push(format!("contexts.catalogue: {e}"));
            None
        }
    }
}

/// The mode `convoi run` would take with this file here, by the daemon's
/// own functions: the VLM client (its keys looked up), the camera, CLIP
/// loaded with the catalogue's prompts.
fn find_mode(base: &Path, cfg: &PlatformConfig, catalogue: &Catalogue) -> ModeFound {
    let vlm = mode::vlm_client(&cfg.vlm).map(|_| ());
    let camera = mode::camera(&cfg.ros);
    let clip = mode::clip(&cfg.clip, base, catalogue);
    let clip_line = clip.as_ref().map(mode::clip_note);
    // The daemon's own choice (robot/active.rs).
    let mode = Mode::choose(vlm.is_ok(), camera.is_ok(), clip.is_ok());
    let needs_key =
        camera.is_ok() && clip.is_ok() && vlm.as_ref().err().is_some_and(|e| e.is_key_not_found());
    let providers: Vec<String> = cfg.vlm.provider.iter().map(|p| p.label()).collect();
    let mut lines = Vec::new();
    lines.push(match &vlm {
        Ok(()) => format!("VLM: {}", providers.join(", then ")),
        Err(e) if e.is_key_not_found() => format!(
            "VLM: {}; its key is not found here ({e}){}",
            providers.join(", then "),
            if cfg.vlm.required {
                "; convoi run refuses to start without it (vlm.required)"
            } else {
                "; convoi run runs as plain DWA without it"
            }
        ),
        Err(e) => e.to_string(),
    });
    lines.push(match &camera {
        Ok(()) => format!(
            "camera: {}",
            match cfg.ros.image_transport {
                ImageTransport::Compressed => cfg.ros.compressed_image_topic(),
                ImageTransport::Raw | ImageTransport::None => cfg.ros.image_topic.clone(),
            }
        ),
        Err(e) => e.clone(),
    });
    lines.push(match clip_line {
        Ok(l) => l,
        Err(e) => e.clone(),
    });
    ModeFound {
        mode,
        needs_key,
        lines,
    }
}
