//! `convoi run`: the daemon on the robot. The lifecycle lives in
//! `convoi_daemon::robot::daemon` (configure → activate → run until a stop
//! signal or a panic → deactivate, one log line per step); this file parses
//! the arguments, loads the platform file and maps the outcome to an exit
//! code: 78 for a configuration error (every failure before DDS opens, so
//! systemd does not restart-loop), 1 for a failure while activating, 70
//! after a panic in a thread (once the robot was stopped and the files
//! closed), 0 otherwise.

use super::config_file;
use super::error_text::error_text;
use convoi_daemon::robot::daemon::{Configured, Setup};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit code of a configuration error (sysexits' EX_CONFIG): the unit's
/// `RestartPreventExitStatus=78` keeps systemd from restarting into it.
pub const EXIT_CONFIG: u8 = 78;

/// Exit code after a panic in one of its threads (sysexits' EX_SOFTWARE),
/// once the robot was stopped and the files closed: systemd restarts it.
pub const EXIT_SOFTWARE: u8 = 70;

/// Arguments of `convoi run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The platform TOML (with its `[ros]` and `[realtime]` sections).
    #[arg(long)]
    pub config: PathBuf,
    /// Stop by itself after this many seconds (for measurements and tests).
    #[arg(long)]
    pub exit_after: Option<f64>,
    /// Record every input, output and decision as MCAP into this directory
    /// (overrides `[record] directory`).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// At exit, write the timing figures (control period error, step time,
    /// scan → cmd_vel latency, missed periods) as JSON to this file.
    #[arg(long)]
    pub stats_out: Option<PathBuf>,
}

/// Runs the daemon.
pub fn run(args: &RunArgs) -> ExitCode {
    let configured = match configure(args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            tracing::error!("configuration failed: {}", error_text(&e));
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let stopped = configured
        .activate()
        .map_err(anyhow::Error::from)
        .and_then(|active| Ok(active.run_until_stopped()?));
    match stopped {
        Ok(d) if d.after_panic() => ExitCode::from(EXIT_SOFTWARE),
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// Loads the platform file and its catalogue, then configures the daemon.
fn configure(args: &RunArgs) -> anyhow::Result<Configured> {
    Ok(Configured::new(Setup {
        config: config_file::load(&args.config)?,
        record: args.record.clone(),
        exit_after: args.exit_after,
        stats_out: args.stats_out.clone(),
    })?)
}
