//! `convoi clip …`: CLIP's tokenizer and preprocessing by hand, to check a
//! deployment against the Python reference.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Subcommand;
use convoi_clip::{PixelValues, Tokenizer, npy, preprocess_file};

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
            let pixels = preprocess_file(&a.image)
                .with_context(|| format!("preprocessing {}", a.image.display()))?;
            npy::write_f32(&a.npy, &PixelValues::SHAPE, &pixels.data)
                .with_context(|| format!("writing {}", a.npy.display()))?;
            eprintln!(
                "wrote {} (float32 {:?})",
                a.npy.display(),
                PixelValues::SHAPE
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
