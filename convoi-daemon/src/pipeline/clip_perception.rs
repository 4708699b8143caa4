//! CLIP as the pipeline's [`Perception`]: the context of each camera image
//! (section IV-A: "This is a picture of c_i" for every catalogue context,
//! softmax of the scaled cosines) and the paved check of an extrapolated
//! point's image patch (section IV-E).
//!
//! Inference runs on the caller's thread — the reference task's, never the
//! control thread's or an async worker's. The text embeddings of the
//! catalogue are computed once and again only when the catalogue changes.

use super::perception::{ContextEstimate, Perception};
use convoi_clip::ClipError;
use convoi_clip::classify::{Classifier, PavedCheck};
use convoi_clip::encoder::{ClipEncoder, EncoderOptions, IoNames, ModelFiles};
use convoi_clip::preprocess;
use convoi_clip::{Backend, Precision};
use convoi_core::config::{
    Catalogue, ClipExecutionProvider, ClipModels, ClipPrecision, ClipSection,
};
use image::RgbImage;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// CLIP with the catalogue's prompts and the paved/unpaved prompts embedded.
#[derive(Debug)]
pub struct ClipPerception {
    encoder: ClipEncoder,
    /// (name, description) of each context, in the classifier's order.
    contexts: Vec<(String, String)>,
    classifier: Classifier,
    paved: PavedCheck,
    paved_threshold: f64,
    text_runs: usize,
    failures: u64,
    models: String,
}

/// CLIP shared by the threads of a simulated run
/// ([`ClipPerception::load_shared`]), and how reports name it.
#[derive(Debug, Clone)]
pub struct SharedClip {
    /// The loaded models.
    pub perception: Arc<Mutex<ClipPerception>>,
    /// `CLIP (<model files> on <backend>)`.
    pub name: String,
}

/// `path` as written in a platform file in directory `base`: relative paths
/// are relative to the file.
pub fn config_path(base: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// The execution provider and precision `section` asks for.
pub fn backend(section: &ClipSection) -> Backend {
    match (section.execution_provider, section.precision) {
        (ClipExecutionProvider::Cpu, _) => Backend::Cpu,
        (ClipExecutionProvider::Openvino, ClipPrecision::F32) => Backend::OpenVino(Precision::F32),
        (ClipExecutionProvider::Openvino, ClipPrecision::Bf16) => {
            Backend::OpenVino(Precision::Bf16)
        }
    }
}

/// How to run the models of `section`, relative paths taken from `base` (the
/// platform file's directory); `None` when no model is configured.
pub fn encoder_options(section: &ClipSection, base: &Path) -> Option<EncoderOptions> {
    let at = |p: &str| config_path(base, p);
    let models = match section.models() {
        ClipModels::None => return None,
        ClipModels::Separate { vision, text } => ModelFiles::Separate {
            vision: at(vision),
            text: at(text),
        },
        ClipModels::Combined(m) => ModelFiles::Combined { model: at(m) },
    };
    let n = &section.names;
    Some(EncoderOptions {
        models,
        onnxruntime: section.onnxruntime.as_deref().map(at),
        intra_threads: section.intra_op_threads,
        backend: backend(section),
        names: IoNames {
            pixel_values: n.pixel_values.clone(),
            image_embeds: n.image_embeds.clone(),
            input_ids: n.input_ids.clone(),
            text_embeds: n.text_embeds.clone(),
            attention_mask: n.attention_mask.clone(),
        },
    })
}

impl ClipPerception {
    /// Loads the models of `section` (paths relative to `base`) and embeds the
    /// prompts of `catalogue`. `Ok(None)` when `[clip]` names no model.
    pub fn load(
        section: &ClipSection,
        base: &Path,
        catalogue: &Catalogue,
    ) -> Result<Option<Self>, ClipError> {
        let Some(options) = encoder_options(section, base) else {
            return Ok(None);
        };
        let describe = match &options.models {
            ModelFiles::Separate { vision, text } => {
                format!("{} + {}", vision.display(), text.display())
            }
            ModelFiles::Combined { model } => model.display().to_string(),
        };
        let describe = format!("{describe} on {}", options.backend);
        let mut encoder = ClipEncoder::load(&options)?;
        let contexts = context_list(catalogue);
        let descriptions: Vec<String> = contexts.iter().map(|c| c.1.clone()).collect();
        let classifier = Classifier::new(&mut encoder, &descriptions)?;
        let paved = PavedCheck::with_descriptions(
            &mut encoder,
            &section.paved_description,
            &section.unpaved_description,
        )?;
        Ok(Some(Self {
            encoder,
            contexts,
            classifier,
            paved,
            paved_threshold: section.paved_threshold,
            text_runs: 1,
            failures: 0,
            models: describe,
        }))
    }

    /// Loads `[clip]` like [`Self::load`], to be shared by the threads of a
    /// simulated run, with the name reports give it (`CLIP (<models>)`).
    /// `Ok(None)` when `[clip]` names no model.
    pub fn load_shared(
        section: &ClipSection,
        base: &Path,
        catalogue: &Catalogue,
    ) -> Result<Option<SharedClip>, ClipError> {
        Ok(Self::load(section, base, catalogue)?.map(|c| SharedClip {
            name: format!("CLIP ({})", c.models()),
            perception: Arc::new(Mutex::new(c)),
        }))
    }

    /// The model files, for logs and reports.
    pub fn models(&self) -> &str {
        &self.models
    }

    /// Switches to `catalogue`'s contexts; the prompts are embedded again only
    /// when a name or description changed.
    pub fn set_catalogue(&mut self, catalogue: &Catalogue) -> Result<(), ClipError> {
        let contexts = context_list(catalogue);
        if contexts == self.contexts {
            return Ok(());
        }
        let descriptions: Vec<String> = contexts.iter().map(|c| c.1.clone()).collect();
        self.classifier = Classifier::new(&mut self.encoder, &descriptions)?;
        self.contexts = contexts;
        self.text_runs += 1;
        Ok(())
    }

    /// How many times the catalogue's prompts were embedded (1 after loading).
    pub fn text_embedding_runs(&self) -> usize {
        self.text_runs
    }

    /// The context of `image` with every p_i.
    pub fn classify(&mut self, image: &RgbImage) -> Result<ContextEstimate, ClipError> {
        let pixels = preprocess(image)?;
        let p = self.classifier.classify(&mut self.encoder, &pixels)?;
        let probabilities: Vec<(String, f64)> = self
            .contexts
            .iter()
            .zip(&p)
            .map(|(c, &p)| (c.0.clone(), p as f64))
            .collect();
        let name = probabilities
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|c| c.0.clone())
            .unwrap_or_default();
        Ok(ContextEstimate {
            name,
            probabilities,
        })
    }

    /// P(paved) of the `size × size` patch of `image` around `pixel`.
    pub fn paved_probability(
        &mut self,
        image: &RgbImage,
        pixel: (f64, f64),
        size: u32,
    ) -> Result<f64, ClipError> {
        let (u, v) = (pixel.0.max(0.0) as u32, pixel.1.max(0.0) as u32);
        self.paved
            .paved_probability(&mut self.encoder, image, u, v, size)
            .map(f64::from)
    }

    /// Logs a failed inference: the first and then every hundredth.
    fn failed(&mut self, what: &str, e: &ClipError) {
        self.failures += 1;
        if self.failures == 1 || self.failures.is_multiple_of(100) {
            tracing::warn!(failures = self.failures, "CLIP {what} failed: {e}");
        }
    }
}

impl Perception for ClipPerception {
    fn context(&mut self, image: &RgbImage) -> Option<ContextEstimate> {
        match self.classify(image) {
            Ok(c) => Some(c),
            Err(e) => {
                self.failed("context detection", &e);
                None
            }
        }
    }

    fn is_paved(&mut self, image: &RgbImage, pixel: (f64, f64), size: u32) -> Option<bool> {
        match self.paved_probability(image, pixel, size) {
            Ok(p) => Some(p >= self.paved_threshold),
            Err(e) => {
                self.failed("paved check", &e);
                None
            }
        }
    }
}

/// Without CLIP on a robot: the context is unknown (queries use the generic
/// prompt) and no patch can be checked (extrapolation asks the VLM instead).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoPerception;

impl Perception for NoPerception {
    fn context(&mut self, _image: &RgbImage) -> Option<ContextEstimate> {
        None
    }

    fn is_paved(&mut self, _image: &RgbImage, _pixel: (f64, f64), _size: u32) -> Option<bool> {
        None
    }
}

fn context_list(catalogue: &Catalogue) -> Vec<(String, String)> {
    catalogue
        .context
        .iter()
        .map(|c| (c.name.clone(), c.description.clone()))
        .collect()
}
