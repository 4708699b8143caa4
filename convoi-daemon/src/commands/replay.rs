//! `convoi replay BAG --config CFG`: a recording played back through the
//! pipeline — in lockstep with its clock or at `--speed X` — answering the
//! VLM from the recording (deterministic), from the live providers, or with
//! the annotator on a simulated run's world; `--out` writes what the
//! pipeline did as a new recording; the summary says how the twists, the
//! queries and the answers differ from the recorded ones.

use super::config_file;
use anyhow::{Context, Result, anyhow};
use convoi_bag::Bag;
use convoi_daemon::pipeline::clip_perception::ClipPerception;
use convoi_daemon::pipeline::http_vlm::HttpVlm;
use convoi_daemon::pipeline::http_vlm::query_deadline;
use convoi_daemon::pipeline::perception::Perception;
use convoi_daemon::replay::{
    AnnotatorWorld, Pace, ReplayOptions, ReplayOutput, ReplaySummary, ReplayTopics, ReplayVlm,
    TRUTH_POSE_TOPIC, replay,
};
use convoi_daemon::simulation::SimRecorder;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Who answers the replay's queries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VlmSource {
    /// The recorded reference paths (the answers as they were): deterministic.
    Recorded,
    /// The `[vlm]` providers of --config, asked on the recorded images.
    Live,
    /// The ground-truth annotator (a stand-in) on the simulated world of a
    /// `convoi demo` / `convoi eval` recording.
    Annotator,
}

/// Arguments of `convoi replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The MCAP recording (or a rosbag2 directory holding one).
    pub bag: PathBuf,
    /// The platform file the pipeline runs with (topics from its `[ros]`).
    #[arg(long)]
    pub config: PathBuf,
    /// Read an input from another topic: `scan=/front/scan`, `odom=…`,
    /// `goal=…`, `image=…`, `compressed_image=…`, `path=…`, `cmd_vel=…` (repeatable).
    #[arg(long = "topic", value_name = "NAME=TOPIC")]
    pub topics: Vec<String>,
    /// Who answers the VLM queries.
    #[arg(long, value_enum, default_value_t = VlmSource::Recorded)]
    pub vlm: VlmSource,
    /// Play at this multiple of the recorded rate (1 = as recorded).
    #[arg(long, conflicts_with = "lockstep")]
    pub speed: Option<f64>,
    /// Play as fast as the machine goes, the pipeline on the recording's clock (the default).
    #[arg(long)]
    pub lockstep: bool,
    /// Write what the pipeline did (inputs as read, twists, paths, marked
    /// images, decisions) as a new MCAP recording.
    #[arg(long, value_name = "OUT.mcap")]
    pub out: Option<PathBuf>,
    /// With --vlm annotator: the scenario (default: the one the recording names).
    #[arg(long)]
    pub scenario: Option<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

fn topics(
    args: &ReplayArgs,
    platform: &convoi_core::config::PlatformConfig,
) -> Result<ReplayTopics> {
    let mut topics = ReplayTopics::from_platform(platform);
    for t in &args.topics {
        let (name, topic) = t
            .split_once('=')
            .ok_or_else(|| anyhow!("--topic {t:?}: expected NAME=TOPIC, e.g. scan=/front/scan"))?;
        let slot = match name {
            "scan" => &mut topics.scan,
            "odom" => &mut topics.odom,
            "goal" => &mut topics.goal,
            "image" => &mut topics.image,
            "compressed_image" => &mut topics.compressed_image,
            "path" => &mut topics.path,
            "cmd_vel" => &mut topics.cmd_vel,
            other => {
                return Err(anyhow!(
                    "--topic {other}=…: the inputs are scan, odom, goal, image, compressed_image, path and cmd_vel"
                ));
            }
        };
        *slot = topic.to_string();
    }
    Ok(topics)
}

fn answers(args: &ReplayArgs, bag: &Bag, loaded: &config_file::Loaded) -> Result<ReplayVlm> {
    let platform = &loaded.platform;
    Ok(match args.vlm {
        VlmSource::Recorded => ReplayVlm::Recorded,
        VlmSource::Live => {
            let client = convoi_vlm::VlmClient::from_config(&platform.vlm)
                .context("--vlm live needs the [vlm] providers of --config")?;
            if client.providers().next().is_none() {
                return Err(anyhow!(
                    "--vlm live: {} has no [[vlm.provider]]",
                    args.config.display()
                ));
            }
            ReplayVlm::Live {
                vlm: HttpVlm::new(client).context("cannot start the VLM's runtime")?,
                deadline: query_deadline(&platform.vlm),
            }
        }
        VlmSource::Annotator => {
            let meta = bag.metadata_named(SimRecorder::METADATA);
            // Said before anything is replayed or written: without the true
            // pose there is nothing for the annotator to answer at.
            if bag.on(TRUTH_POSE_TOPIC).next().is_none() {
                return Err(anyhow!(
                    "--vlm annotator: {} has no {TRUTH_POSE_TOPIC}{}: the annotator answers on the \
                     simulator's world at the robot's true pose, which only the simulator's own \
                     recordings hold (convoi demo, convoi eval); a recording convoi run made \
                     (against convoi sim serve too) is a robot's: replay it with --vlm recorded \
                     or --vlm live",
                    bag.path.display(),
                    if meta.is_none() {
                        format!(" and no {} metadata", SimRecorder::METADATA)
                    } else {
                        String::new()
                    }
                ));
            }
            let name = match (&args.scenario, meta.and_then(|m| m.get("scenario"))) {
                (Some(s), _) => s.clone(),
                (None, Some(s)) => s.clone(),
                (None, None) => {
                    return Err(anyhow!(
                        "--vlm annotator: {} has the simulator's ground truth but no {} metadata naming its scenario: give --scenario",
                        bag.path.display(),
                        SimRecorder::METADATA
                    ));
                }
            };
            let seed = meta
                .and_then(|m| m.get("seed"))
                .and_then(|s| s.parse().ok())
                .unwrap_or(1);
            let render_scale = meta
                .and_then(|m| m.get("render_scale"))
                .and_then(|s| s.parse().ok())
                .unwrap_or(1.0);
            // The annotator's latency in the run recorded, or the platform's t_query.
            let latency = meta
                .and_then(|m| m.get("annotator_latency_s"))
                .and_then(|s| s.parse().ok())
                .unwrap_or(platform.reference.t_query);
            let scenario = convoi_daemon::simulation::scenarios::find_scenario(&name)?;
            ReplayVlm::Annotator(Box::new(AnnotatorWorld::new(
                scenario,
                seed,
                platform,
                render_scale,
                latency,
            )))
        }
    })
}

fn perception(args: &ReplayArgs, loaded: &config_file::Loaded) -> Option<Box<dyn Perception>> {
    if args.vlm == VlmSource::Recorded {
        return None;
    }
    let base = args.config.parent().unwrap_or_else(|| Path::new("."));
    match ClipPerception::load(&loaded.platform.clip, base, &loaded.catalogue) {
        Ok(Some(c)) => {
            eprintln!("context detection: CLIP ({})", c.models());
            Some(Box::new(c))
        }
        Ok(None) if args.vlm == VlmSource::Annotator => {
            eprintln!(
                "context detection: the simulated world's ground truth (a stand-in for CLIP)"
            );
            None
        }
        Ok(None) => {
            eprintln!(
                "context detection: none ([clip] names no model): every query uses the generic prompt"
            );
            None
        }
        Err(e) => {
            eprintln!("context detection: none ([clip] cannot be used: {e})");
            None
        }
    }
}

/// Runs the replay.
pub fn run(args: &ReplayArgs) -> Result<ExitCode> {
    let loaded = config_file::load(&args.config)?;
    let topics = topics(args, &loaded.platform)?;
    let pace = match args.speed {
        Some(x) if x.is_finite() && (0.01..=1000.0).contains(&x) => Pace::Speed(x),
        Some(x) => return Err(anyhow!("--speed {x}: allowed 0.01 to 1000")),
        None => Pace::Lockstep,
    };
    if let Some(out) = &args.out
        && super::same_file(out, &args.bag)
    {
        return Err(anyhow!(
            "--out {} would overwrite the recording being replayed",
            out.display()
        ));
    }
    let bag =
        Bag::read(&args.bag).with_context(|| format!("cannot read {}", args.bag.display()))?;
    if bag.truncated {
        eprintln!(
            "note: {} was cut short (no footer): replaying what its complete chunks hold",
            bag.path.display()
        );
    }
    let vlm = answers(args, &bag, &loaded)?;
    // A replay that fails from here on leaves no --out file behind.
    let mut unfinished = Unfinished(None);
    let output = match &args.out {
        Some(path) => {
            let mut o = ReplayOutput::create(path, &loaded.platform, topics.outputs())
                .with_context(|| format!("cannot create {}", path.display()))?;
            unfinished.0 = Some(path.clone());
            o.metadata(
                "convoi.replay",
                BTreeMap::from([
                    ("source".to_string(), bag.path.display().to_string()),
                    ("vlm".to_string(), vlm.name().to_string()),
                ]),
            );
            for (name, entries) in &bag.metadata {
                o.metadata(name, entries.clone());
            }
            Some(o)
        }
        None => None,
    };
    let options = ReplayOptions {
        perception: perception(args, &loaded),
        vlm,
        pace,
        output,
    };
    let bar = ProgressBar::new(bag.messages.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} replay [{bar:40}] {pos}/{len} messages ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (summary, output) = replay(
        &bag,
        &loaded.platform,
        &loaded.catalogue,
        &topics,
        options,
        &mut |i, _| {
            if i % 64 == 0 {
                bar.set_position(i as u64);
            }
        },
    )?;
    bar.finish_and_clear();
    let written = match (output, &args.out) {
        (Some(o), Some(path)) => {
            o.finish()
                .with_context(|| format!("cannot write {}", path.display()))?;
            unfinished.0 = None;
            Some(path.clone())
        }
        _ => None,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary, &bag, &topics, args.vlm);
        if let Some(p) = written {
            println!("what the pipeline did: {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The `--out` file of a replay that has not finished, removed when it
/// is dropped (the replay failed: its header alone would be left).
struct Unfinished(Option<PathBuf>);

impl Drop for Unfinished {
    fn drop(&mut self) {
        if let Some(path) = &self.0 {
            let _ = std::fs::remove_file(path);
        }
    }
}

fn print_summary(s: &ReplaySummary, bag: &Bag, topics: &ReplayTopics, vlm: VlmSource) {
    println!(
        "replayed {} control steps from {} (VLM: {}; {} reference paths)",
        s.steps,
        bag.path.display(),
        match vlm {
            VlmSource::Recorded => "the recorded answers",
            VlmSource::Live => "the live providers",
            VlmSource::Annotator => "the ground-truth annotator (a stand-in)",
        },
        s.paths
    );
    if !s.camera {
        println!(
            "the bag has no camera ({} or {}): DWA only",
            topics.image, topics.compressed_image
        );
    }
    if s.compared > 0 {
        println!(
            "twists against the recorded cmd_vel: {} of {} identical bit for bit; RMS difference v {:.3e} m/s, ω {:.3e} rad/s; largest {:.3e}",
            s.identical, s.compared, s.rms_v, s.rms_w, s.max_diff
        );
    } else {
        println!(
            "the bag has no cmd_vel on {}: no twist to compare with",
            topics.cmd_vel
        );
    }
    let q = &s.queries;
    if vlm == VlmSource::Recorded {
        println!(
            "queries: {} recorded ({} answered); the replay took the recorded paths",
            q.recorded_queries, q.recorded_answers
        );
    } else {
        println!(
            "queries: {} recorded, {} replayed; of those compared, {} sent at another time, {} for another reason, {} with other markers",
            q.recorded_queries, q.replayed_queries, q.other_time, q.other_reason, q.other_markers
        );
        println!(
            "answers: {} recorded, {} replayed; {} name other markers{}",
            q.recorded_answers,
            q.replayed_answers,
            q.other_numbers,
            q.first_difference
                .as_deref()
                .map(|d| format!(" (first: {d})"))
                .unwrap_or_default()
        );
    }
    if s.skipped > 0 {
        println!(
            "{} messages skipped; the first: {}",
            s.skipped,
            s.first_skip.as_deref().unwrap_or("")
        );
    }
}
