//! # convoi-vlm
//!
//! The large-VLM step of CoNVOI (sections IV-A and IV-C of the paper): a
//! number-marked camera image and a behaviour prompt go to a vision-language
//! model over HTTP, and the model's answer becomes an ordered list of marker
//! numbers, the reference path M_ref.
//!
//! - [`prompt`]: the behaviour prompt T_b of a context (or the "no CbP"
//!   prompt), built from the texts of the context catalogue.
//! - [`parse_answer`]: the marker list from whatever the model said (JSON, a
//!   code fence, prose, ranges, repeats). Pure; never panics.
//! - [`VlmClient`]: the providers (OpenAI chat completions and anything that
//!   speaks it, such as vLLM, Ollama or llama.cpp; Gemini generateContent),
//!   tried in order, with one query in flight, a minimum interval, timeouts,
//!   retries on 429/5xx honouring `Retry-After`, and cancellation by newer
//!   queries.
//! - [`SecretString`]: the API key, read from an environment variable or a
//!   systemd credential and never printed.
#![forbid(unsafe_code)]

mod answer;
mod client;
mod error;
mod image;
mod parse;
pub mod prompt;
mod provider;
mod retry;
mod secret;
mod settings;
mod tls;

pub use answer::{Usage, VlmAnswer};
pub use client::{VlmClient, VlmQuery};
pub use error::{FailureReason, ProviderFailure, SetupError, VlmError};
pub use image::{ImageError, JpegImage};
pub use parse::{MAX_MARKERS, ParseError, ParsedAnswer, parse_answer};
pub use provider::{error_message, reply_text};
pub use secret::{CREDENTIALS_DIRECTORY, SecretString, load_api_key};
pub use settings::{FlowSettings, ProviderSettings};
