//! `convoi check-config FILE…`

use super::bounded_read;
use convoi_core::config::{
    FileKind, PLATFORM_SECTIONS, file_kind, parse_catalogue, parse_platform,
};
use convoi_daemon::robot::preflight;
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
}

impl Checked {
    fn problems(problems: Vec<String>) -> Self {
        Self {
            kind: None,
            problems,
            hint: None,
        }
    }
}

/// Checks each file; a platform file's catalogue is checked with it.
pub fn run(args: &CheckConfigArgs) -> ExitCode {
    let mut failed = false;
    for file in &args.files {
        let checked = check_file(file);
        let kind = checked.kind.map(|k| format!(" ({k})")).unwrap_or_default();
        if checked.problems.is_empty() {
            println!("{}: ok{kind}", file.display());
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
            problems: vec![],
            hint: None,
        },
        Err(e) => Checked {
            kind: Some("scenario file".into()),
            problems: match e.problems() {
                [] => vec![e.to_string()],
                problems => problems.iter().map(|p| p.to_string()).collect(),
            },
            hint: None,
        },
    }
}

/// A platform file and the catalogue it names.
fn check_platform(path: &Path, text: &str) -> Checked {
    let cfg = match parse_platform(text) {
        Ok(cfg) => cfg,
        Err(e) => {
            let problems = e.problems();
            // Nothing in it is a platform section: say what was expected.
            let hint = (!problems.is_empty()
                && problems.iter().all(|p| p.message == "unknown section"))
            .then(|| {
                format!(
                    "read as a platform file, whose sections are {}; a context catalogue has \
                     [[context]] tables, a scenario file family, start, goal and [[region]] / \
                     [[wall]] tables",
                    PLATFORM_SECTIONS.join(", ")
                )
            });
            return Checked {
                kind: None,
                problems: problems.iter().map(|p| p.to_string()).collect(),
                hint,
            };
        }
    };
    let cat = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&cfg.contexts.catalogue);
    let mut problems =
        match bounded_read::read_text(&cat, bounded_read::CATALOGUE_BYTES, "context catalogue") {
            Ok(t) => match parse_catalogue(&t) {
                Ok(_) => vec![],
                Err(e) => e
                    .problems()
                    .iter()
                    .map(|p| format!("contexts.catalogue ({}): {p}", cat.display()))
                    .collect(),
            },
            Err(e) => vec![format!("contexts.catalogue: {e}")],
        };
    // DDS pinned to an address this host does not have would run deaf.
    problems.extend(preflight::interfaces_not_on_host(&cfg.ros));
    Checked::problems(problems)
}
