//! `convoi replay BAG --config CFG`: a recording played back through the
//! pipeline's control step in lockstep with its clock, the reference paths
//! as recorded (deterministic), and a summary of how the replayed twists
//! differ from the recorded ones.

use crate::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_bag::Bag;
use convoi_daemon::replay::{ReplayTopics, replay};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The MCAP recording (or a rosbag2 directory holding one).
    pub bag: PathBuf,
    /// The platform file the pipeline runs with (topics from its `[ros]`).
    #[arg(long)]
    pub config: PathBuf,
    /// Read an input from another topic: `scan=/front/scan`, `odom=…`,
    /// `goal=…`, `path=…`, `cmd_vel=…` (repeatable).
    #[arg(long = "topic", value_name = "NAME=TOPIC")]
    pub topics: Vec<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the replay.
pub fn run(args: &ReplayArgs) -> Result<ExitCode> {
    let loaded = config_file::load(&args.config)?;
    let mut topics = ReplayTopics::from_platform(&loaded.platform);
    for t in &args.topics {
        let (name, topic) = t
            .split_once('=')
            .ok_or_else(|| anyhow!("--topic {t:?}: expected NAME=TOPIC, e.g. scan=/front/scan"))?;
        let slot = match name {
            "scan" => &mut topics.scan,
            "odom" => &mut topics.odom,
            "goal" => &mut topics.goal,
            "path" => &mut topics.path,
            "cmd_vel" => &mut topics.cmd_vel,
            other => {
                return Err(anyhow!(
                    "--topic {other}=…: the inputs are scan, odom, goal, path and cmd_vel"
                ));
            }
        };
        *slot = topic.to_string();
    }
    let bag =
        Bag::read(&args.bag).with_context(|| format!("cannot read {}", args.bag.display()))?;
    if bag.truncated {
        eprintln!(
            "note: {} was cut short (no footer): replaying what its complete chunks hold",
            bag.path.display()
        );
    }
    let bar = ProgressBar::new(bag.messages.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} replay [{bar:40}] {pos}/{len} messages ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let summary = replay(&bag, &loaded.platform, &topics, &mut |i, _| {
        if i % 256 == 0 {
            bar.set_position(i as u64);
        }
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "replayed {} control steps from {} ({} reference paths from the recording)",
        summary.steps,
        bag.path.display(),
        summary.paths
    );
    if summary.compared > 0 {
        println!(
            "against the recorded cmd_vel: {} of {} twists identical bit for bit; RMS difference v {:.3e} m/s, ω {:.3e} rad/s; largest {:.3e}",
            summary.identical, summary.compared, summary.rms_v, summary.rms_w, summary.max_diff
        );
    } else {
        println!(
            "the bag has no cmd_vel on {}: nothing to compare with",
            topics.cmd_vel
        );
    }
    if summary.skipped > 0 {
        println!(
            "{} messages skipped; the first: {}",
            summary.skipped,
            summary.first_skip.as_deref().unwrap_or("")
        );
    }
    Ok(ExitCode::SUCCESS)
}
