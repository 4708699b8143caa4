//! `convoi vlm ask`: one reference-path query by hand, printing the numbers,
//! latency, provider and the raw answer.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use convoi_vlm::prompt::prompt_for;
use convoi_vlm::{JpegImage, VlmAnswer, VlmClient, VlmError, VlmQuery};

use super::config_file;

/// `convoi vlm …`
#[derive(Debug, clap::Args)]
pub struct VlmArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: VlmCommand,
}

/// Subcommands of `convoi vlm`.
#[derive(Debug, Subcommand)]
pub enum VlmCommand {
    /// Ask the configured VLM providers once for a reference path on a marked image.
    Ask(VlmAskArgs),
}

/// Arguments of `convoi vlm ask`.
#[derive(Debug, clap::Args)]
pub struct VlmAskArgs {
    /// Platform TOML: its [vlm] providers and its context catalogue.
    #[arg(long)]
    pub config: PathBuf,
    /// The number-marked image: JPEG is sent as is, another format (the PNG
    /// of `convoi mark`) is converted to JPEG first.
    #[arg(long)]
    pub image: PathBuf,
    /// N: the image carries the markers 1 to N (1 to 999).
    #[arg(long, value_parser = super::values::markers)]
    pub markers: u32,
    /// The context whose behaviour goes into the prompt (a name from the catalogue).
    #[arg(long, required_unless_present = "no_cbp")]
    pub context: Option<String>,
    /// The "no CbP" ablation: the catalogue's one detailed prompt instead of the context's.
    #[arg(long)]
    pub no_cbp: bool,
    /// Print the prompt before asking.
    #[arg(long)]
    pub show_prompt: bool,
}

/// Runs `convoi vlm …`; errors are printed by the caller.
pub fn run(args: &VlmArgs) -> Result<ExitCode> {
    match &args.command {
        VlmCommand::Ask(a) => ask(a),
    }
}

fn ask(args: &VlmAskArgs) -> Result<ExitCode> {
    let cfg = config_file::load(&args.config)?;
    let vlm = &cfg.platform.vlm;
    if vlm.provider.is_empty() {
        bail!(
            "{} has no [[vlm.provider]]: add one (see docs/vlm.md)",
            args.config.display()
        );
    }
    let no_cbp = args.no_cbp || vlm.no_cbp;
    let prompt = prompt_for(
        &cfg.catalogue,
        args.context.as_deref(),
        no_cbp,
        args.markers,
    )
    .with_context(|| format!("in {}", cfg.catalogue_path.display()))?;
    let image = read_jpeg(&args.image)?;
    let client = VlmClient::from_config(vlm).with_context(|| {
        format!(
            "cannot set up the VLM providers of {}",
            args.config.display()
        )
    })?;
    if args.show_prompt {
        println!("prompt:\n{prompt}\n");
    }
    let query = VlmQuery {
        image,
        prompt,
        markers: args.markers,
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    match runtime.block_on(client.ask(query)) {
        Ok(answer) => {
            print_answer(&answer, args.markers);
            Ok(ExitCode::SUCCESS)
        }
        Err(VlmError::AllFailed(failures)) => {
            for f in &failures {
                if let Some(raw) = &f.raw {
                    eprintln!("raw answer of {}:\n{raw}", f.provider);
                }
            }
            Err(VlmError::AllFailed(failures)).context("the VLM gave no usable answer")
        }
        Err(e) => Err(e).context("the VLM gave no usable answer"),
    }
}

/// The image as JPEG bytes: a JPEG file as is, any other image re-encoded.
fn read_jpeg(path: &std::path::Path) -> Result<JpegImage> {
    use super::bounded_read;
    let bytes = bounded_read::read(path, bounded_read::IMAGE_FILE_BYTES, "image")?;
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return JpegImage::new(bytes).with_context(|| format!("image {}", path.display()));
    }
    let decoded = convoi_core::camera::decode::decode_rgb(&bytes, None)
        .with_context(|| format!("{} is not an image convoi can read", path.display()))?;
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&decoded)
        .with_context(|| format!("cannot convert {} to JPEG", path.display()))?;
    tracing::info!("{} converted to JPEG for the VLM", path.display());
    JpegImage::new(jpeg).with_context(|| format!("image {}", path.display()))
}

fn list<T: ToString>(values: &[T]) -> String {
    values
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn print_answer(a: &VlmAnswer, markers: u32) {
    println!("numbers:  [{}]", list(&a.numbers));
    if !a.dropped.is_empty() {
        println!(
            "dropped:  {} (not on the image: markers are 1 to {markers})",
            list(&a.dropped)
        );
    }
    if !a.repeated.is_empty() {
        println!("repeated: {}", list(&a.repeated));
    }
    println!(
        "latency:  {:.3} s (waited {:.3} s for vlm.min_interval_s)",
        a.latency.as_secs_f64(),
        a.waited.as_secs_f64()
    );
    println!(
        "provider: {} ({} request{})",
        a.provider,
        a.attempts,
        if a.attempts == 1 { "" } else { "s" }
    );
    for f in &a.failovers {
        println!("failover: {f}");
    }
    if let Some(u) = &a.usage {
        let n = |v: Option<u64>| v.map_or("?".to_string(), |v| v.to_string());
        println!(
            "tokens:   prompt {}, completion {}, total {}",
            n(u.prompt_tokens),
            n(u.completion_tokens),
            n(u.total_tokens)
        );
    }
    println!("raw answer:\n{}", a.raw);
}
