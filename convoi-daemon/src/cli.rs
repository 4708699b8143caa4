//! The command line.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// CoNVOI: context-aware robot navigation with vision-language models.
#[derive(Debug, Parser)]
#[command(name = "convoi", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate platform files and context catalogues: prints "ok" or every problem, exit 1 on problems.
    CheckConfig(CheckConfigArgs),
}

/// Arguments of `convoi check-config`.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// Platform TOML files or context catalogues (the kind is recognised from the content).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}
