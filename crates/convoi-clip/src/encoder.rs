//! Image and text embeddings from CLIP ONNX models in either standard layout:
//!
//! - **separate**: a vision model (`pixel_values` → `image_embeds`) and a text
//!   model (`input_ids`[, `attention_mask`] → `text_embeds`), as Hugging Face
//!   optimum / transformers.js export them (`vision_model.onnx`, `text_model.onnx`);
//! - **combined**: optimum's `CLIPModel` export `model.onnx` with inputs
//!   `input_ids` [N,77] int64, `pixel_values` [N,3,224,224] f32,
//!   `attention_mask` [N,77] int64 and outputs `logits_per_image`,
//!   `logits_per_text`, `text_embeds`, `image_embeds`. Images are embedded by
//!   feeding one dummy text (the tokenized empty string) and reading
//!   `image_embeds`; texts by feeding one all-zero image and reading `text_embeds`.
//!
//! Input and output names are read from the model and can be overridden.

use crate::backend::{self, Backend};
use crate::error::ClipError;
use crate::preprocess::{INPUT_SIZE, PixelValues};
use crate::tokenizer::{CONTEXT_LENGTH, Tokenizer};
use ort::session::Session;
use ort::session::SessionInputValue;
use ort::value::Tensor;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The model file(s) of one of the two standard CLIP ONNX layouts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ModelFiles {
    /// A vision model and a text model (two sessions).
    Separate {
        /// The vision model (`pixel_values` → `image_embeds`).
        vision: PathBuf,
        /// The text model (`input_ids`[, `attention_mask`] → `text_embeds`).
        text: PathBuf,
    },
    /// One model with both towers (`input_ids`, `pixel_values`, `attention_mask`
    /// → `text_embeds`, `image_embeds`, logits).
    Combined {
        /// The combined model (`model.onnx`).
        model: PathBuf,
    },
}

/// Where the models are and how to run them.
#[derive(Debug, Clone)]
pub struct EncoderOptions {
    /// The model file(s).
    pub models: ModelFiles,
    /// The ONNX Runtime library (else `ORT_DYLIB_PATH` or the usual locations).
    pub onnxruntime: Option<PathBuf>,
    /// Intra-op threads per session (1 leaves the control thread its core on a 2-core computer).
    pub intra_threads: usize,
    /// The execution provider (OpenVINO needs an ONNX Runtime built with it).
    pub backend: Backend,
    /// Name overrides; `None` reads them from the model.
    pub names: IoNames,
}

/// Input/output names; `None` means "as in the model": the standard name if
/// the model has it, else (in a separate model only) its first input/output.
/// A name that is given must exist in the model.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct IoNames {
    /// Image input (standard `pixel_values`).
    pub pixel_values: Option<String>,
    /// Image-embedding output (standard `image_embeds`).
    pub image_embeds: Option<String>,
    /// Token-id input (standard `input_ids`).
    pub input_ids: Option<String>,
    /// Text-embedding output (standard `text_embeds`).
    pub text_embeds: Option<String>,
    /// Attention-mask input (standard `attention_mask`; fed only if the model has it).
    pub attention_mask: Option<String>,
}

/// The resolved names of the vision side.
#[derive(Debug, Clone)]
struct VisionIo {
    pixel_values: String,
    image_embeds: String,
}

/// The resolved names of the text side.
#[derive(Debug, Clone)]
struct TextIo {
    input_ids: String,
    attention_mask: Option<String>,
    text_embeds: String,
}

/// The loaded session(s).
#[derive(Debug)]
enum Sessions {
    Separate {
        vision: Session,
        vision_path: PathBuf,
        text: Session,
        text_path: PathBuf,
    },
    Combined {
        session: Session,
        path: PathBuf,
    },
}

/// CLIP's two encoders on ONNX Runtime, with the tokenizer.
#[derive(Debug)]
pub struct ClipEncoder {
    sessions: Sessions,
    vision_io: VisionIo,
    text_io: TextIo,
    tokenizer: Tokenizer,
}

fn model_err(model: &Path, e: impl std::fmt::Display) -> ClipError {
    ClipError::Model {
        model: model.display().to_string(),
        message: e.to_string(),
    }
}

/// Pick a required name: the override (which must exist), else the standard
/// name, else (if `fallback_first`) the first one.
fn pick(
    names: &[String],
    wanted: Option<&str>,
    standard: &str,
    fallback_first: bool,
    model: &Path,
    what: &str,
) -> Result<String, ClipError> {
    if let Some(w) = wanted {
        return names.iter().find(|n| *n == w).cloned().ok_or_else(|| {
            model_err(
                model,
                format!("has no {what} named {w:?} (it has {names:?})"),
            )
        });
    }
    let found = names.iter().find(|n| *n == standard);
    let found = if fallback_first {
        found.or_else(|| names.first())
    } else {
        found
    };
    found.cloned().ok_or_else(|| {
        model_err(
            model,
            format!(
                "has no {what} named {standard:?} (it has {names:?}; name the right one in the configuration)"
            ),
        )
    })
}

/// The attention mask: the override (which must exist), else `attention_mask` if the model has it.
fn pick_mask(
    names: &[String],
    wanted: Option<&str>,
    model: &Path,
) -> Result<Option<String>, ClipError> {
    match wanted {
        Some(_) => pick(names, wanted, "attention_mask", false, model, "input").map(Some),
        None => Ok(names.iter().find(|x| *x == "attention_mask").cloned()),
    }
}

fn open(path: &Path, options: &EncoderOptions) -> Result<Session, ClipError> {
    if !path.is_file() {
        return Err(model_err(path, "file does not exist"));
    }
    let env = crate::runtime::environment(options.onnxruntime.as_deref())?;
    let threads = options.intra_threads.max(1);
    let builder = Session::builder(env)
        .map_err(|e| model_err(path, e))?
        .with_intra_threads(threads)
        .map_err(|e| model_err(path, e))?;
    backend::register(options.backend, builder, threads, path)?
        .commit_from_file(path)
        .map_err(|e| model_err(path, e))
}

fn io_names(session: &Session) -> (Vec<String>, Vec<String>) {
    (
        session
            .inputs()
            .iter()
            .map(|o| o.name().to_string())
            .collect(),
        session
            .outputs()
            .iter()
            .map(|o| o.name().to_string())
            .collect(),
    )
}

/// One named input of a run.
type Input<'a> = (Cow<'a, str>, SessionInputValue<'a>);

/// Run `session` and copy out the f32 output `output` (with its shape).
fn run_f32(
    session: &mut Session,
    path: &Path,
    inputs: Vec<Input<'_>>,
    output: &str,
) -> Result<(Vec<usize>, Vec<f32>), ClipError> {
    let outputs = session.run(inputs).map_err(|e| model_err(path, e))?;
    let value = outputs
        .get(output)
        .ok_or_else(|| model_err(path, format!("gave no output {output:?}")))?;
    let (shape, data) = value
        .try_extract_tensor::<f32>()
        .map_err(|e| model_err(path, format!("output {output:?}: {e}")))?;
    let shape = shape
        .iter()
        .map(|&d| usize::try_from(d).unwrap_or(0))
        .collect();
    Ok((shape, data.to_vec()))
}

impl ClipEncoder {
    /// Load the model(s) (and ONNX Runtime, once per process) and resolve the input/output names.
    pub fn load(options: &EncoderOptions) -> Result<Self, ClipError> {
        let n = &options.names;
        let (sessions, vision_io, text_io) = match &options.models {
            ModelFiles::Separate { vision, text } => {
                let vs = open(vision, options)?;
                let ts = open(text, options)?;
                let (vi, vo) = io_names(&vs);
                let vision_io = VisionIo {
                    pixel_values: pick(
                        &vi,
                        n.pixel_values.as_deref(),
                        "pixel_values",
                        true,
                        vision,
                        "input",
                    )?,
                    image_embeds: pick(
                        &vo,
                        n.image_embeds.as_deref(),
                        "image_embeds",
                        true,
                        vision,
                        "output",
                    )?,
                };
                let (ti, to) = io_names(&ts);
                let text_io = TextIo {
                    input_ids: pick(
                        &ti,
                        n.input_ids.as_deref(),
                        "input_ids",
                        true,
                        text,
                        "input",
                    )?,
                    attention_mask: pick_mask(&ti, n.attention_mask.as_deref(), text)?,
                    text_embeds: pick(
                        &to,
                        n.text_embeds.as_deref(),
                        "text_embeds",
                        true,
                        text,
                        "output",
                    )?,
                };
                let sessions = Sessions::Separate {
                    vision: vs,
                    vision_path: vision.clone(),
                    text: ts,
                    text_path: text.clone(),
                };
                (sessions, vision_io, text_io)
            }
            ModelFiles::Combined { model } => {
                let session = open(model, options)?;
                let (i, o) = io_names(&session);
                let vision_io = VisionIo {
                    pixel_values: pick(
                        &i,
                        n.pixel_values.as_deref(),
                        "pixel_values",
                        false,
                        model,
                        "input",
                    )?,
                    image_embeds: pick(
                        &o,
                        n.image_embeds.as_deref(),
                        "image_embeds",
                        false,
                        model,
                        "output",
                    )?,
                };
                let text_io = TextIo {
                    input_ids: pick(
                        &i,
                        n.input_ids.as_deref(),
                        "input_ids",
                        false,
                        model,
                        "input",
                    )?,
                    attention_mask: pick_mask(&i, n.attention_mask.as_deref(), model)?,
                    text_embeds: pick(
                        &o,
                        n.text_embeds.as_deref(),
                        "text_embeds",
                        false,
                        model,
                        "output",
                    )?,
                };
                let sessions = Sessions::Combined {
                    session,
                    path: model.clone(),
                };
                (sessions, vision_io, text_io)
            }
        };
        Ok(Self {
            sessions,
            vision_io,
            text_io,
            tokenizer: Tokenizer::new()?,
        })
    }

    /// The text inputs (ids and, if the model has one, the mask) for `texts`.
    fn text_inputs(&self, texts: &[&str], path: &Path) -> Result<Vec<Input<'static>>, ClipError> {
        let mut ids = Vec::with_capacity(texts.len() * CONTEXT_LENGTH);
        let mut mask = Vec::with_capacity(texts.len() * CONTEXT_LENGTH);
        for t in texts {
            let (i, m) = self.tokenizer.tokenize_padded(t);
            ids.extend_from_slice(&i);
            mask.extend_from_slice(&m);
        }
        let shape = [texts.len(), CONTEXT_LENGTH];
        let mut inputs: Vec<Input<'static>> = vec![(
            Cow::Owned(self.text_io.input_ids.clone()),
            Tensor::from_array((shape, ids))
                .map_err(|e| model_err(path, e))?
                .into_dyn()
                .into(),
        )];
        if let Some(m) = &self.text_io.attention_mask {
            inputs.push((
                Cow::Owned(m.clone()),
                Tensor::from_array((shape, mask))
                    .map_err(|e| model_err(path, e))?
                    .into_dyn()
                    .into(),
            ));
        }
        Ok(inputs)
    }

    /// The pixel input for one image.
    fn pixel_input(&self, data: Vec<f32>, path: &Path) -> Result<Input<'static>, ClipError> {
        let tensor = Tensor::from_array(([1usize, 3, INPUT_SIZE, INPUT_SIZE], data))
            .map_err(|e| model_err(path, e))?;
        Ok((
            Cow::Owned(self.vision_io.pixel_values.clone()),
            tensor.into_dyn().into(),
        ))
    }

    /// The image embedding of one preprocessed image (not normalised).
    pub fn embed_image(&mut self, pixels: &PixelValues) -> Result<Vec<f32>, ClipError> {
        let (path, inputs) = match &self.sessions {
            Sessions::Separate { vision_path, .. } => (
                vision_path.clone(),
                vec![self.pixel_input(pixels.data.clone(), vision_path)?],
            ),
            Sessions::Combined { path, .. } => {
                // One dummy text: the tokenized empty string (start, end, padding).
                let mut inputs = self.text_inputs(&[""], path)?;
                inputs.push(self.pixel_input(pixels.data.clone(), path)?);
                (path.clone(), inputs)
            }
        };
        let output = self.vision_io.image_embeds.clone();
        let session = match &mut self.sessions {
            Sessions::Separate { vision, .. } => vision,
            Sessions::Combined { session, .. } => session,
        };
        let (_, data) = run_f32(session, &path, inputs, &output)?;
        Ok(data)
    }

    /// The text embeddings of `texts` (one row each, not normalised).
    pub fn embed_texts(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, ClipError> {
        if texts.is_empty() {
            return Ok(Vec::new());
        }
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let (path, inputs) = match &self.sessions {
            Sessions::Separate { text_path, .. } => {
                (text_path.clone(), self.text_inputs(&refs, text_path)?)
            }
            Sessions::Combined { path, .. } => {
                // One all-zero image alongside the texts.
                let mut inputs = self.text_inputs(&refs, path)?;
                inputs.push(self.pixel_input(vec![0.0; 3 * INPUT_SIZE * INPUT_SIZE], path)?);
                (path.clone(), inputs)
            }
        };
        let output = self.text_io.text_embeds.clone();
        let session = match &mut self.sessions {
            Sessions::Separate { text, .. } => text,
            Sessions::Combined { session, .. } => session,
        };
        let (shape, data) = run_f32(session, &path, inputs, &output)?;
        if shape.first() != Some(&texts.len()) || data.len() % texts.len() != 0 {
            return Err(model_err(
                &path,
                format!(
                    "output {output:?} has shape {shape:?}, expected [{}, dim]",
                    texts.len()
                ),
            ));
        }
        let dim = data.len() / texts.len();
        Ok(data.chunks(dim.max(1)).map(<[f32]>::to_vec).collect())
    }
}
