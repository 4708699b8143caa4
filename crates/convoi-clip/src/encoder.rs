//! Image and text embeddings from CLIP ONNX models: separate vision
//! (`pixel_values` → `image_embeds`) and text (`input_ids`[, `attention_mask`]
//! → `text_embeds`) models, as Hugging Face optimum / transformers.js export
//! them. Input and output names are read from the model and can be overridden.

use crate::error::ClipError;
use crate::preprocess::{INPUT_SIZE, PixelValues};
use crate::tokenizer::{CONTEXT_LENGTH, Tokenizer};
use ort::session::Session;
use ort::value::Tensor;
use std::path::{Path, PathBuf};

/// Where the models are and how to run them.
#[derive(Debug, Clone)]
pub struct EncoderOptions {
    /// The vision model (`pixel_values` → `image_embeds`).
    pub vision_model: PathBuf,
    /// The text model (`input_ids`[, `attention_mask`] → `text_embeds`).
    pub text_model: PathBuf,
    /// The ONNX Runtime library (else `ORT_DYLIB_PATH` or the usual locations).
    pub onnxruntime: Option<PathBuf>,
    /// Intra-op threads per session (1 leaves the control thread its core on a 2-core computer).
    pub intra_threads: usize,
    /// Name overrides; `None` reads them from the model.
    pub names: IoNames,
}

/// Input/output names; `None` means "as in the model" (the standard names if present, else the first).
#[derive(Debug, Clone, Default)]
pub struct IoNames {
    /// Vision input (standard `pixel_values`).
    pub pixel_values: Option<String>,
    /// Vision output (standard `image_embeds`).
    pub image_embeds: Option<String>,
    /// Text input (standard `input_ids`).
    pub input_ids: Option<String>,
    /// Text output (standard `text_embeds`).
    pub text_embeds: Option<String>,
}

/// The resolved names of one session.
#[derive(Debug, Clone)]
struct Io {
    input: String,
    mask: Option<String>,
    output: String,
}

/// CLIP's two encoders on ONNX Runtime, with the tokenizer.
#[derive(Debug)]
pub struct ClipEncoder {
    vision: Session,
    text: Session,
    vision_io: Io,
    text_io: Io,
    tokenizer: Tokenizer,
}

fn model_err(model: &Path, e: impl std::fmt::Display) -> ClipError {
    ClipError::Model {
        model: model.display().to_string(),
        message: e.to_string(),
    }
}

/// Pick a name: the override (which must exist), else the standard name, else the only/first one.
fn pick(
    names: &[String],
    wanted: Option<&str>,
    standard: &str,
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
    names
        .iter()
        .find(|n| *n == standard)
        .or_else(|| names.first())
        .cloned()
        .ok_or_else(|| model_err(model, format!("has no {what}")))
}

fn open(path: &Path, options: &EncoderOptions) -> Result<Session, ClipError> {
    if !path.is_file() {
        return Err(model_err(path, "file does not exist"));
    }
    let env = crate::runtime::environment(options.onnxruntime.as_deref())?;
    Session::builder(env)
        .map_err(|e| model_err(path, e))?
        .with_intra_threads(options.intra_threads.max(1))
        .map_err(|e| model_err(path, e))?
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

impl ClipEncoder {
    /// Load both models (and ONNX Runtime, once per process).
    pub fn load(options: &EncoderOptions) -> Result<Self, ClipError> {
        let vision = open(&options.vision_model, options)?;
        let text = open(&options.text_model, options)?;
        let n = &options.names;
        let (vi, vo) = io_names(&vision);
        let vision_io = Io {
            input: pick(
                &vi,
                n.pixel_values.as_deref(),
                "pixel_values",
                &options.vision_model,
                "input",
            )?,
            mask: None,
            output: pick(
                &vo,
                n.image_embeds.as_deref(),
                "image_embeds",
                &options.vision_model,
                "output",
            )?,
        };
        let (ti, to) = io_names(&text);
        let text_io = Io {
            input: pick(
                &ti,
                n.input_ids.as_deref(),
                "input_ids",
                &options.text_model,
                "input",
            )?,
            mask: ti.iter().find(|x| *x == "attention_mask").cloned(),
            output: pick(
                &to,
                n.text_embeds.as_deref(),
                "text_embeds",
                &options.text_model,
                "output",
            )?,
        };
        Ok(Self {
            vision,
            text,
            vision_io,
            text_io,
            tokenizer: Tokenizer::new()?,
        })
    }

    /// The image embedding of one preprocessed image (not normalised).
    pub fn embed_image(&mut self, pixels: &PixelValues) -> Result<Vec<f32>, ClipError> {
        let err = |e: ort::Error| ClipError::Model {
            model: "vision".into(),
            message: e.to_string(),
        };
        let tensor = Tensor::from_array(([1usize, 3, INPUT_SIZE, INPUT_SIZE], pixels.data.clone()))
            .map_err(err)?;
        let outputs = self
            .vision
            .run(vec![(self.vision_io.input.as_str(), tensor.into_dyn())])
            .map_err(err)?;
        let value = outputs
            .get(&self.vision_io.output)
            .ok_or_else(|| ClipError::Model {
                model: "vision".into(),
                message: format!("no output {:?}", self.vision_io.output),
            })?;
        let (_, data) = value.try_extract_tensor::<f32>().map_err(err)?;
        Ok(data.to_vec())
    }

    /// The text embeddings of `texts` (one row each, not normalised).
    pub fn embed_texts(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, ClipError> {
        let err = |e: ort::Error| ClipError::Model {
            model: "text".into(),
            message: e.to_string(),
        };
        if texts.is_empty() {
            return Ok(Vec::new());
        }
        let mut ids = Vec::with_capacity(texts.len() * CONTEXT_LENGTH);
        let mut mask = Vec::with_capacity(texts.len() * CONTEXT_LENGTH);
        for t in texts {
            let (i, m) = self.tokenizer.tokenize_padded(t);
            ids.extend_from_slice(&i);
            mask.extend_from_slice(&m);
        }
        let shape = [texts.len(), CONTEXT_LENGTH];
        let mut inputs = vec![(
            self.text_io.input.clone(),
            Tensor::from_array((shape, ids)).map_err(err)?.into_dyn(),
        )];
        if let Some(m) = &self.text_io.mask {
            inputs.push((
                m.clone(),
                Tensor::from_array((shape, mask)).map_err(err)?.into_dyn(),
            ));
        }
        let outputs = self.text.run(inputs).map_err(err)?;
        let value = outputs
            .get(&self.text_io.output)
            .ok_or_else(|| ClipError::Model {
                model: "text".into(),
                message: format!("no output {:?}", self.text_io.output),
            })?;
        let (_, data) = value.try_extract_tensor::<f32>().map_err(err)?;
        let dim = data.len() / texts.len();
        Ok(data.chunks(dim.max(1)).map(<[f32]>::to_vec).collect())
    }
}
