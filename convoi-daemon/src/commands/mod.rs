//! The subcommands: one file per command, each owning its arguments;
//! `main.rs` parses and dispatches.

pub mod bag;
pub mod bounded_read;
pub mod check_config;
pub mod clip;
pub mod compare_paths;
pub mod config_file;
pub mod demo;
pub mod error_text;
pub mod eval;
pub mod mark;
pub mod models;
pub mod replay;
pub mod run;
pub mod sim;
pub mod sim_serve;
pub mod soak;
pub mod values;
pub mod vlm;

use std::path::Path;

/// Whether `a` and `b` name the same file (the same path, or both exist and
/// resolve to one file): an output that would overwrite an input.
pub fn same_file(a: &Path, b: &Path) -> bool {
    a == b
        || matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
}
