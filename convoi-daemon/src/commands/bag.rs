//! `convoi bag info FILE`: what an MCAP recording holds — topics, types,
//! counts, rates, sizes, duration, and a summary of convoi's decisions — for
//! people without the MCAP CLI. Reads convoi's recordings and rosbag2's
//! (a directory or its `.mcap` file); a cut file is read up to its last
//! complete chunk, and says so.

use anyhow::{Context, Result};
use clap::Subcommand;
use convoi_bag::Bag;
use convoi_daemon::pipeline::decisions::DECISIONS_TOPIC;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi bag`.
#[derive(Debug, clap::Args)]
pub struct BagArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: BagCommand,
}

/// Subcommands of `convoi bag`.
#[derive(Debug, Subcommand)]
pub enum BagCommand {
    /// Topics, types, counts, rates, duration and decisions of an MCAP file.
    Info(BagInfoArgs),
}

/// Arguments of `convoi bag info`.
#[derive(Debug, clap::Args)]
pub struct BagInfoArgs {
    /// An MCAP file, or a rosbag2 directory holding one.
    pub file: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `convoi bag …`.
pub fn run(args: &BagArgs) -> Result<ExitCode> {
    match &args.command {
        BagCommand::Info(a) => info(a),
    }
}

fn info(args: &BagInfoArgs) -> Result<ExitCode> {
    // Streamed: no message is held, however large the file or what its
    // chunks decompress to (convoi_bag::reader's limits).
    let mut decisions: BTreeMap<String, u64> = BTreeMap::new();
    let bag = Bag::scan(&args.file, |m| {
        if m.topic != DECISIONS_TOPIC {
            return;
        }
        let kind = serde_json::from_slice::<serde_json::Value>(m.data)
            .ok()
            .and_then(|v| v["kind"].as_str().map(str::to_string))
            .unwrap_or_else(|| "unreadable".into());
        *decisions.entry(kind).or_default() += 1;
    })
    .with_context(|| format!("cannot read {}", args.file.display()))?;
    let topics = &bag.topics;
    let (first, last) = topics
        .values()
        .fold((u64::MAX, 0), |(f, l), t| (f.min(t.first), l.max(t.last)));
    let duration = if last >= first {
        (last - first) as f64 * 1e-9
    } else {
        0.0
    };
    if args.json {
        let json = serde_json::json!({
            "file": bag.path,
            "profile": bag.profile,
            "library": bag.library,
            "truncated": bag.truncated,
            "stopped": bag.stopped,
            "messages": bag.messages,
            "duration_s": duration,
            "topics": topics,
            "decisions": decisions,
            "metadata": bag
                .metadata
                .iter()
                .map(|(n, m)| serde_json::json!({"name": n, "entries": m}))
                .collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("file:      {}", bag.path.display());
    println!("profile:   {}  library: {}", bag.profile, bag.library);
    if bag.truncated {
        println!(
            "truncated: the file has no footer (its writer stopped); read up to its last complete chunk{}",
            bag.stopped
                .as_deref()
                .map(|s| format!(" ({s})"))
                .unwrap_or_default()
        );
    }
    println!("duration:  {duration:.3} s, {} messages", bag.messages);
    let width = topics.keys().map(|t| t.len()).max().unwrap_or(5).max(5);
    println!(
        "\n{:<width$}  {:<34} {:>8} {:>9} {:>12}",
        "topic", "type", "count", "rate Hz", "bytes"
    );
    for (name, t) in topics {
        let rate = if t.last > t.first && t.count > 1 {
            (t.count - 1) as f64 / ((t.last - t.first) as f64 * 1e-9)
        } else {
            0.0
        };
        let ty = if t.schema.is_empty() {
            &t.encoding
        } else {
            &t.schema
        };
        println!(
            "{name:<width$}  {ty:<34} {:>8} {rate:>9.2} {:>12}",
            t.count, t.bytes
        );
    }
    if !decisions.is_empty() {
        println!("\ndecisions ({DECISIONS_TOPIC}):");
        for (kind, n) in &decisions {
            println!("  {kind:<24} {n}");
        }
    }
    for (name, entries) in &bag.metadata {
        let e: Vec<String> = entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!("\nmetadata {name}: {}", e.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}
