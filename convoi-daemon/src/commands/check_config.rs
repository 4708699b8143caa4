//! `convoi check-config FILE…`

use convoi_core::config::{FileKind, file_kind, parse_catalogue, parse_platform};
use convoi_daemon::bounded_read;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi check-config`.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// Platform TOML files or context catalogues (the kind is recognised from the content).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// Checks each file; a platform file's catalogue is checked with it.
pub fn run(args: &CheckConfigArgs) -> ExitCode {
    let mut failed = false;
    for file in &args.files {
        let problems = check_file(file);
        if problems.is_empty() {
            println!("{}: ok", file.display());
        } else {
            failed = true;
            println!("{}: {} problem(s)", file.display(), problems.len());
            for p in problems {
                println!("  {p}");
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Every problem with one file, as printable lines.
fn check_file(path: &Path) -> Vec<String> {
    let text = match bounded_read::read_text(path, bounded_read::CONFIG_BYTES, "config file") {
        Ok(t) => t,
        Err(e) => return vec![e.to_string()],
    };
    match file_kind(&text) {
        Some(FileKind::Catalogue) => match parse_catalogue(&text) {
            Ok(_) => vec![],
            Err(e) => e.problems().iter().map(|p| p.to_string()).collect(),
        },
        Some(FileKind::Platform) | None => match parse_platform(&text) {
            Ok(cfg) => {
                let cat = path
                    .parent()
                    .unwrap_or_else(|| Path::new("."))
                    .join(&cfg.contexts.catalogue);
                match bounded_read::read_text(
                    &cat,
                    bounded_read::CATALOGUE_BYTES,
                    "context catalogue",
                ) {
                    Ok(t) => match parse_catalogue(&t) {
                        Ok(_) => vec![],
                        Err(e) => e
                            .problems()
                            .iter()
                            .map(|p| format!("contexts.catalogue ({}): {p}", cat.display()))
                            .collect(),
                    },
                    Err(e) => vec![format!("contexts.catalogue: {e}")],
                }
            }
            Err(e) => e.problems().iter().map(|p| p.to_string()).collect(),
        },
    }
}
