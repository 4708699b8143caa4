//! What a query returns: the markers, and everything needed to judge the answer.

use std::time::Duration;

use crate::error::ProviderFailure;

/// Token counts as the server reported them (fields it left out are `None`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Usage {
    /// Input tokens (OpenAI `prompt_tokens`, Gemini `promptTokenCount`).
    pub prompt_tokens: Option<u64>,
    /// Output tokens (OpenAI `completion_tokens`, Gemini `candidatesTokenCount`).
    pub completion_tokens: Option<u64>,
    /// All tokens (OpenAI `total_tokens`, Gemini `totalTokenCount`).
    pub total_tokens: Option<u64>,
}

/// A usable answer: M_ref and how it came about.
#[derive(Debug, Clone, PartialEq)]
pub struct VlmAnswer {
    /// M_ref: marker numbers in order, each once, all on the image.
    pub numbers: Vec<u32>,
    /// Numbers the model named that are not on the image (dropped).
    pub dropped: Vec<i64>,
    /// Markers the model named more than once (a sign of the repeating-pattern hallucination).
    pub repeated: Vec<u32>,
    /// The model's text as received.
    pub raw: String,
    /// From the first request of this query to the parsed answer (failover and retries included).
    pub latency: Duration,
    /// Time spent waiting for the minimum interval before the first request.
    pub waited: Duration,
    /// Token usage, when the server reported it.
    pub usage: Option<Usage>,
    /// Label of the provider that answered.
    pub provider: String,
    /// HTTP requests sent to that provider (1 + retries).
    pub attempts: u32,
    /// The providers tried before it, in order, and why each failed.
    pub failovers: Vec<ProviderFailure>,
}
