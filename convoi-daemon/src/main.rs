//! `convoi`: the CoNVOI navigation daemon and its tools. This file parses
//! the command line and dispatches; each subcommand lives in `commands/`
//! with its arguments.
#![forbid(unsafe_code)]

mod commands;

use clap::{Parser, Subcommand};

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
    /// Validate platform files, context catalogues and scenarios: prints "ok" (and the mode a platform file runs in) or every problem, exit 1 on problems (`--strict`: also on a file that can only run as plain DWA).
    CheckConfig(crate::commands::check_config::CheckConfigArgs),
    /// Number the free space of one camera image (for tuning a camera): writes the marked PNG and its marker table as JSON.
    Mark(crate::commands::mark::MarkArgs),
    /// The main job: CoNVOI and plain DWA through a scenario of the built-in simulator, with plots and metrics.
    Demo(crate::commands::demo::DemoArgs),
    /// Every scenario × method in the simulator: tables like the paper's Table I and II (CSV, JSON, Markdown).
    Eval(crate::commands::eval::EvalArgs),
    /// Compare a candidate path with a reference path (CSV `x,y`): discrete Fréchet distance, lengths, normalised length.
    ComparePaths(crate::commands::compare_paths::ComparePathsArgs),
    /// Query the large VLM by hand: `convoi vlm ask` prints the marker numbers, latency, provider and raw answer.
    Vlm(crate::commands::vlm::VlmArgs),
    /// The daemon on the robot: ROS 2 over DDS, the real-time control thread, sd_notify (see docs/robot.md).
    Run(crate::commands::run::RunArgs),
    /// The built-in simulator's tools: `convoi sim render` writes a scenario's camera view and top-down map; `convoi sim serve` runs it as a ROS 2 robot.
    Sim(crate::commands::sim::SimArgs),
    /// CLIP by hand: `convoi clip tokenize TEXT`, `convoi clip preprocess IMAGE --npy OUT`, `convoi clip classify --config C IMAGE`.
    Clip(crate::commands::clip::ClipArgs),
    /// Play a recording back through the pipeline's control step (recorded paths, lockstep) and compare the twists.
    Replay(crate::commands::replay::ReplayArgs),
    /// MCAP recordings: `convoi bag info FILE` (topics, types, counts, duration, decisions).
    Bag(crate::commands::bag::BagArgs),
    /// Every built-in scenario in a loop, in real time, for N minutes: memory over time, control-step lateness and missed periods, queries, collisions (`convoi soak --minutes 60`).
    Soak(crate::commands::soak::SoakArgs),
    /// Model downloads: `convoi models fetch [NAME...]` (resumes, verifies size and sha256), `convoi models list`.
    Models(crate::commands::models::ModelsArgs),
}

fn main() -> std::process::ExitCode {
    // stderr, /rosout while the daemon runs; RUST_LOG or convoi's default
    // filter (its DDS stack at WARN, less its noise).
    convoi_daemon::logging::init();
    let cli = Cli::parse();
    match cli.command {
        Command::CheckConfig(args) => commands::check_config::run(&args),
        Command::Mark(args) => report(commands::mark::run(&args)),
        Command::ComparePaths(args) => report(commands::compare_paths::run(&args)),
        Command::Demo(args) => report(commands::demo::run(&args)),
        Command::Run(args) => commands::run::run(&args),
        Command::Eval(args) => report(commands::eval::run(&args)),
        Command::Vlm(args) => report(commands::vlm::run(&args)),
        Command::Sim(args) => report(commands::sim::run(&args)),
        Command::Clip(args) => report(commands::clip::run(&args)),
        Command::Models(args) => report(commands::models::run(&args)),
        Command::Bag(args) => report(commands::bag::run(&args)),
        Command::Replay(args) => report(commands::replay::run(&args)),
        Command::Soak(args) => report(commands::soak::run(&args)),
    }
}

/// Prints an error with its whole chain of context and turns it into exit code 1.
fn report(result: anyhow::Result<std::process::ExitCode>) -> std::process::ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", commands::error_text::error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
