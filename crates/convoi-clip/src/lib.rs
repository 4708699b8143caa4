//! CLIP on ONNX Runtime for CoNVOI (sections IV-A and IV-E of the paper):
//! OpenAI's tokenizer, CLIP's image preprocessing, image and text embeddings,
//! context classification and the paved-patch check.

pub mod backend;
pub mod bicubic;
pub mod error;
pub mod npy;
pub mod preprocess;
pub mod text_clean;
pub mod tokenizer;

pub use backend::{Backend, Precision};
pub use error::ClipError;
pub use preprocess::{PixelValues, preprocess, preprocess_file};
pub use tokenizer::Tokenizer;
pub mod classify;
pub mod encoder;
pub mod runtime;
