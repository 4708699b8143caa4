//! `convoi clip …`: CLIP's tokenizer, preprocessing and context
//! classification by hand, to check a deployment against the Python
//! reference and its models on an image.

use std::path::PathBuf;
use std::process::ExitCode;

use super::bounded_read;
use anyhow::{Context, Result};
use clap::Subcommand;
use convoi_clip::classify::Classifier;
use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames, ModelFiles};
use convoi_clip::{PixelValues, Tokenizer, npy, preprocess};

use super::config_file;
use convoi_daemon::pipeline::clip_perception::{backend, config_path, encoder_options};

/// `convoi clip …`
#[derive(Debug, clap::Args)]
pub struct ClipArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: ClipCommand,
}

/// Subcommands of `convoi clip`.
#[derive(Debug, Subcommand)]
pub enum ClipCommand {
    /// Print the CLIP token ids of TEXT as a JSON list (start and end tokens included, no padding).
    Tokenize(TokenizeArgs),
    /// Preprocess an image as CLIP does and write the [1, 3, 224, 224] float32 tensor as .npy.
    Preprocess(PreprocessArgs),
    /// Classify an image against the platform's context catalogue: one line per context with p_i.
    Classify(ClassifyArgs),
}

/// Arguments of `convoi clip classify`.
#[derive(Debug, clap::Args)]
pub struct ClassifyArgs {
    /// Platform TOML: its context catalogue gives the prompts "This is a picture of {description}".
    #[arg(long)]
    pub config: PathBuf,
    /// The camera image (PNG or JPEG).
    pub image: PathBuf,
    /// CLIP vision model (ONNX: pixel_values → image_embeds); with --text-model.
    #[arg(long, requires = "text_model", conflicts_with = "model")]
    pub vision_model: Option<PathBuf>,
    /// CLIP text model (ONNX: input_ids[, attention_mask] → text_embeds); with --vision-model.
    #[arg(long, requires = "vision_model", conflicts_with = "model")]
    pub text_model: Option<PathBuf>,
    /// Combined CLIP model (ONNX: input_ids, pixel_values, attention_mask → text_embeds, image_embeds),
    /// instead of --vision-model and --text-model. Without any of the three, the
    /// models of the platform file's [clip] section are used.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// libonnxruntime.so (default: [clip].onnxruntime, $ORT_DYLIB_PATH, then the usual library locations).
    #[arg(long)]
    pub onnxruntime: Option<PathBuf>,
    /// ONNX Runtime intra-op threads (default: [clip].intra_op_threads, which defaults to 1).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object {context: p} instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `convoi clip tokenize`.
#[derive(Debug, clap::Args)]
pub struct TokenizeArgs {
    /// The text (truncated to CLIP's 77 tokens, keeping the end token).
    pub text: String,
}

/// Arguments of `convoi clip preprocess`.
#[derive(Debug, clap::Args)]
pub struct PreprocessArgs {
    /// The image (PNG or JPEG).
    pub image: PathBuf,
    /// Where to write the tensor (.npy).
    #[arg(long)]
    pub npy: PathBuf,
}

/// Runs `convoi clip …`; errors are printed by the caller.
pub fn run(args: &ClipArgs) -> Result<ExitCode> {
    match &args.command {
        ClipCommand::Tokenize(a) => {
            let tokenizer = Tokenizer::new().context("loading the CLIP tokenizer")?;
            let ids = tokenizer.tokenize(&a.text);
            println!(
                "{}",
                serde_json::to_string(&ids).context("encoding the ids")?
            );
        }
        ClipCommand::Preprocess(a) => {
            let pixels = bounded_read::read_image(&a.image)
                .and_then(|img| Ok(preprocess(&img)?))
                .with_context(|| format!("preprocessing {}", a.image.display()))?;
            npy::write_f32(&a.npy, &PixelValues::SHAPE, &pixels.data)
                .with_context(|| format!("writing {}", a.npy.display()))?;
            eprintln!(
                "wrote {} (float32 {:?})",
                a.npy.display(),
                PixelValues::SHAPE
            );
        }
        ClipCommand::Classify(a) => classify(a)?,
    }
    Ok(ExitCode::SUCCESS)
}

fn classify(args: &ClassifyArgs) -> Result<()> {
    let cfg = config_file::load(&args.config)?;
    let section = &cfg.platform.clip;
    let base = args
        .config
        .parent()
        .unwrap_or_else(|| std::path::Path::new("."));
    let flagged = |models| EncoderOptions {
        models,
        onnxruntime: None,
        intra_threads: section.intra_op_threads,
        backend: backend(section),
        names: IoNames::default(),
    };
    let mut options = match (&args.model, &args.vision_model, &args.text_model) {
        (Some(model), _, _) => flagged(ModelFiles::Combined {
            model: model.clone(),
        }),
        (None, Some(vision), Some(text)) => flagged(ModelFiles::Separate {
            vision: vision.clone(),
            text: text.clone(),
        }),
        _ => encoder_options(section, base).ok_or_else(|| {
            anyhow::anyhow!(
                "give --model, or --vision-model and --text-model, or name the models in [clip] of {}",
                args.config.display()
            )
        })?,
    };
    // [clip]'s library and threads unless the flags say otherwise.
    options.onnxruntime = args
        .onnxruntime
        .clone()
        .or_else(|| section.onnxruntime.as_deref().map(|p| config_path(base, p)));
    if let Some(threads) = args.threads {
        options.intra_threads = threads;
    }
    let mut encoder = ClipEncoder::load(&options).context("loading the CLIP models")?;
    eprintln!(
        "CLIP on {}{}",
        options.backend,
        convoi_clip::runtime::loaded_library()
            .map(|l| format!(", ONNX Runtime {}", l.display()))
            .unwrap_or_default()
    );
    let names: Vec<&str> = cfg
        .catalogue
        .context
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let descriptions: Vec<String> = cfg
        .catalogue
        .context
        .iter()
        .map(|c| c.description.clone())
        .collect();
    let classifier =
        Classifier::new(&mut encoder, &descriptions).context("embedding the context prompts")?;
    let pixels = bounded_read::read_image(&args.image)
        .and_then(|img| Ok(preprocess(&img)?))
        .with_context(|| format!("preprocessing {}", args.image.display()))?;
    let p = classifier
        .classify(&mut encoder, &pixels)
        .context("classifying the image")?;
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .zip(&p)
            .map(|(n, p)| (n.to_string(), serde_json::json!(p)))
            .collect();
        println!("{}", serde_json::Value::Object(map));
    } else {
        let width = names.iter().map(|n| n.len()).max().unwrap_or(7).max(7);
        println!("{:width$}  {:>8}  description", "context", "p");
        for ((name, prob), d) in names.iter().zip(&p).zip(&descriptions) {
            println!("{name:width$}  {prob:>8.4}  This is a picture of {d}");
        }
    }
    Ok(())
}
