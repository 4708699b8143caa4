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
    /// Number the free space of one camera image (for tuning a camera): writes the marked PNG and its marker table as JSON.
    Mark(MarkArgs),
    /// Compare a candidate path with a reference path (CSV `x,y`): discrete Fréchet distance, lengths, normalised length.
    ComparePaths(ComparePathsArgs),
    /// Query the large VLM by hand: `convoi vlm ask` prints the marker numbers, latency, provider and raw answer.
    Vlm(crate::vlm_ask::VlmArgs),
}

/// Arguments of `convoi check-config`.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// Platform TOML files or context catalogues (the kind is recognised from the content).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// Arguments of `convoi mark`.
#[derive(Debug, clap::Args)]
pub struct MarkArgs {
    /// Platform TOML (camera, grid, marking).
    #[arg(long)]
    pub config: PathBuf,
    /// Camera image (PNG or JPEG), rectified.
    #[arg(long)]
    pub image: PathBuf,
    /// LaserScan as JSON with the sensor_msgs/LaserScan field names.
    #[arg(long)]
    pub scan: PathBuf,
    /// Where to write the marked PNG; the marker table goes beside it as .json.
    #[arg(long)]
    pub out: PathBuf,
    /// Context whose marker rows to use (default: the platform's).
    #[arg(long)]
    pub context: Option<String>,
    /// The "no MMVM" ablation: number every candidate, obstacles included.
    #[arg(long)]
    pub no_mmvm: bool,
}

/// Arguments of `convoi compare-paths`.
#[derive(Debug, clap::Args)]
pub struct ComparePathsArgs {
    /// The reference path (e.g. a teleoperated drive), CSV with header `x,y`, metres.
    #[arg(long)]
    pub reference: PathBuf,
    /// The path to compare, same format.
    #[arg(long)]
    pub candidate: PathBuf,
    /// Print one JSON object (keys: frechet, reference_length, candidate_length, normalized_length, …).
    #[arg(long)]
    pub json: bool,
}
