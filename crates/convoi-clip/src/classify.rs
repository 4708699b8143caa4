//! Zero-shot classification as in CLIP (and CoNVOI's context detection and
//! paved check): prompts "This is a picture of {description}", cosine
//! similarity of the normalised embeddings × logit scale, softmax.

use crate::encoder::ClipEncoder;
use crate::error::ClipError;
use crate::preprocess::{PixelValues, preprocess};
use image::RgbImage;

/// CLIP's learned logit scale (exp(4.6052) = 100).
pub const LOGIT_SCALE: f32 = 100.0;

/// The prompt for a description.
pub fn prompt(description: &str) -> String {
    format!("This is a picture of {description}")
}

/// The descriptions of the paved check: paved first, unpaved second. As in
/// the paper (section IV-E), sidewalks and indoor floors are paved; grass,
/// gravel and asphalt (the road) are not. The platform file's `[clip]`
/// section has the same defaults and can change them.
pub const PAVED_DESCRIPTIONS: [&str; 2] = [
    "a paved surface such as a sidewalk or an indoor floor",
    "an unpaved surface such as grass, gravel or an asphalt road",
];

/// Scale a vector to unit length (a zero vector stays zero).
fn normalised(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        v.iter().map(|x| x / n).collect()
    } else {
        v.to_vec()
    }
}

/// Softmax of `LOGIT_SCALE × cos(image, text_i)` over the (already normalised) text embeddings.
pub fn probabilities(image: &[f32], texts: &[Vec<f32>]) -> Vec<f32> {
    let image = normalised(image);
    let logits: Vec<f32> = texts
        .iter()
        .map(|t| LOGIT_SCALE * t.iter().zip(&image).map(|(a, b)| a * b).sum::<f32>())
        .collect();
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exp: Vec<f32> = logits.iter().map(|l| (l - max).exp()).collect();
    let sum: f32 = exp.iter().sum();
    exp.iter().map(|e| e / sum).collect()
}

/// A classifier over fixed descriptions; their text embeddings are computed once, at construction.
#[derive(Debug, Clone)]
pub struct Classifier {
    descriptions: Vec<String>,
    text_embeddings: Vec<Vec<f32>>,
}

impl Classifier {
    /// Embed the prompts of `descriptions` (call again only when the catalogue changes).
    pub fn new(encoder: &mut ClipEncoder, descriptions: &[String]) -> Result<Self, ClipError> {
        if descriptions.is_empty() {
            return Err(ClipError::NoPrompts);
        }
        let prompts: Vec<String> = descriptions.iter().map(|d| prompt(d)).collect();
        let text_embeddings = encoder
            .embed_texts(&prompts)?
            .iter()
            .map(|e| normalised(e))
            .collect();
        Ok(Self {
            descriptions: descriptions.to_vec(),
            text_embeddings,
        })
    }

    /// The descriptions, in the order of [`Classifier::classify`]'s probabilities.
    pub fn descriptions(&self) -> &[String] {
        &self.descriptions
    }

    /// p_i for each description.
    pub fn classify(
        &self,
        encoder: &mut ClipEncoder,
        pixels: &PixelValues,
    ) -> Result<Vec<f32>, ClipError> {
        let image = encoder.embed_image(pixels)?;
        Ok(probabilities(&image, &self.text_embeddings))
    }
}

/// The `n_pat × n_pat` patch centred on pixel (`u`, `v`), shifted to stay inside
/// the image (and smaller only when the image is).
pub fn crop_patch(img: &RgbImage, u: u32, v: u32, n_pat: u32) -> RgbImage {
    let (w, h) = img.dimensions();
    let pw = n_pat.min(w).max(1);
    let ph = n_pat.min(h).max(1);
    let x0 = u.saturating_sub(pw / 2).min(w.saturating_sub(pw));
    let y0 = v.saturating_sub(ph / 2).min(h.saturating_sub(ph));
    image::imageops::crop_imm(img, x0, y0, pw, ph).to_image()
}

/// The paved-patch check (section IV-E): P(paved) for the patch around (`u`, `v`).
#[derive(Debug, Clone)]
pub struct PavedCheck {
    classifier: Classifier,
}

impl PavedCheck {
    /// Embed the paved and unpaved prompts once.
    pub fn new(encoder: &mut ClipEncoder) -> Result<Self, ClipError> {
        Self::with_descriptions(encoder, PAVED_DESCRIPTIONS[0], PAVED_DESCRIPTIONS[1])
    }

    /// The check with other descriptions of paved and unpaved ground.
    pub fn with_descriptions(
        encoder: &mut ClipEncoder,
        paved: &str,
        unpaved: &str,
    ) -> Result<Self, ClipError> {
        let d = vec![paved.to_string(), unpaved.to_string()];
        Ok(Self {
            classifier: Classifier::new(encoder, &d)?,
        })
    }

    /// The probability that the `n_pat × n_pat` patch around pixel (`u`, `v`) is paved.
    pub fn paved_probability(
        &self,
        encoder: &mut ClipEncoder,
        img: &RgbImage,
        u: u32,
        v: u32,
        n_pat: u32,
    ) -> Result<f32, ClipError> {
        let patch = crop_patch(img, u, v, n_pat);
        let p = self.classifier.classify(encoder, &preprocess(&patch)?)?;
        Ok(p[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_of_scaled_cosines() {
        let texts = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        // cos = 0.6 and 0.8 → logits 60 and 80 → p = 1 / (1 + e^20).
        let p = probabilities(&[3.0, 4.0], &texts);
        let expected = 1.0 / (1.0 + 20f32.exp());
        assert!(
            (p[0] - expected).abs() < 1e-9 && (p[1] - (1.0 - expected)).abs() < 1e-6,
            "{p:?}"
        );
    }

    #[test]
    fn patch_stays_inside_the_image() {
        let img = RgbImage::new(640, 480);
        let p = crop_patch(&img, 5, 470, 200);
        assert_eq!(p.dimensions(), (200, 200));
        let small = crop_patch(&RgbImage::new(100, 50), 50, 25, 200);
        assert_eq!(small.dimensions(), (100, 50));
    }
}
