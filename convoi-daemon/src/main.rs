//! `convoi`: the CoNVOI navigation daemon and its tools.

mod check_config;
mod cli;
mod commands;
mod clip_cmd;
mod compare_paths;
mod config_file;
mod demo;
mod eval;
mod mark;
mod models_cmd;
mod sim_render;
mod vlm_ask;

use clap::Parser;

/// The log filter without `RUST_LOG`: RustDDS and ros2-client log every
/// topic they create and, at shutdown, errors about sockets they are closing;
/// `RUST_LOG=info,rustdds=info` shows them when DDS itself needs debugging.
const DEFAULT_LOG: &str = "info,rustdds=off,ros2_client=error";

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_LOG)),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = cli::Cli::parse();
    match cli.command {
        cli::Command::CheckConfig(args) => check_config::run(&args),
        cli::Command::Mark(args) => report(mark::run(&args)),
        cli::Command::ComparePaths(args) => report(compare_paths::run(&args)),
        cli::Command::Demo(args) => report(demo::run(&args)),
        cli::Command::Run(args) => commands::run::run(&args),
        cli::Command::Eval(args) => report(eval::run(&args)),
        cli::Command::Vlm(args) => report(vlm_ask::run(&args)),
        cli::Command::Sim(args) => report(sim_render::run(&args)),
        cli::Command::Clip(args) => report(clip_cmd::run(&args)),
        cli::Command::Models(args) => report(models_cmd::run(&args)),
    }
}

/// Prints an error with its whole chain of context and turns it into exit code 1.
fn report(result: anyhow::Result<std::process::ExitCode>) -> std::process::ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
