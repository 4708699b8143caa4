//! Errors of this crate. None of them contains an API key: texts that came
//! from a server are passed through [`crate::SecretString::redact_in`] first.

use std::time::Duration;

use thiserror::Error;

use crate::parse::ParseError;

/// A provider cannot be set up from its config.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SetupError {
    /// None of the key sources a provider names yields a key.
    #[error("{provider}: no API key found: {tried}")]
    KeyNotFound {
        /// `vlm.provider[i].`
        provider: String,
        /// What was tried, in order.
        tried: String,
    },
    /// A key source yields something unusable.
    #[error("{key}: {problem}")]
    BadKey {
        /// The config key of the source.
        key: String,
        /// What is wrong (never the key itself).
        problem: String,
    },
    /// The HTTP client cannot be built (TLS roots, for instance).
    #[error("vlm.provider[{index}]: cannot build the HTTP client: {message}")]
    Client {
        /// The provider's index.
        index: usize,
        /// reqwest's explanation.
        message: String,
    },
}

/// Why one provider gave no usable answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FailureReason {
    /// No complete answer within the per-request timeout.
    #[error("no answer within {0:?} (vlm.timeout_s)")]
    Timeout(Duration),
    /// The connection could not be made.
    #[error("cannot connect: {0}")]
    Connect(String),
    /// The connection broke, or the body was cut short.
    #[error("transport error: {0}")]
    Transport(String),
    /// A non-success HTTP status (after the allowed retries, for 429 and 5xx).
    #[error("HTTP {status}: {message}")]
    Status {
        /// The status code.
        status: u16,
        /// The server's error message, shortened and with the key redacted.
        message: String,
    },
    /// 429/503 with a `Retry-After` longer than the longest allowed wait.
    #[error(
        "HTTP {status} with Retry-After {retry_after:?}, longer than vlm.retry_max_wait_s = {max_wait:?}"
    )]
    RetryAfterTooLong {
        /// The status code.
        status: u16,
        /// What the server asked for.
        retry_after: Duration,
        /// The configured limit.
        max_wait: Duration,
    },
    /// A success status with a body that is not the API's JSON.
    #[error("malformed response: {0}")]
    Malformed(String),
    /// Well-formed JSON without answer text (blocked, refused, out of tokens).
    #[error("no answer text: {0}")]
    NoText(String),
    /// Answer text without a usable marker list.
    #[error("unusable answer: {0}")]
    Answer(ParseError),
}

/// One provider that was tried and did not give a usable answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ProviderFailure {
    /// The provider's label.
    pub provider: String,
    /// HTTP requests sent to it (1 + retries).
    pub attempts: u32,
    /// Why it was given up.
    pub reason: FailureReason,
    /// The model's text, when it answered but the answer was unusable.
    pub raw: Option<String>,
}

impl std::fmt::Display for ProviderFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({} request{}): {}",
            self.provider,
            self.attempts,
            if self.attempts == 1 { "" } else { "s" },
            self.reason
        )
    }
}

/// A query that produced no answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum VlmError {
    /// The config lists no provider.
    #[error("no VLM provider is configured: add a [[vlm.provider]] table to the platform file")]
    NoProviders,
    /// A newer query (or [`crate::VlmClient::cancel`]) replaced this one.
    #[error("the query was superseded by a newer one")]
    Superseded,
    /// The number of markers is unusable (0, or above [`crate::MAX_MARKERS`]).
    #[error("{0}")]
    Markers(ParseError),
    /// Every provider failed; each reason in order.
    #[error("every VLM provider failed: {}", join(.0))]
    AllFailed(Vec<ProviderFailure>),
}

fn join(failures: &[ProviderFailure]) -> String {
    failures
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}
