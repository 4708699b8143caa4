//! The `[vlm]` config turned into what the client runs with.

use std::ffi::OsString;
use std::time::Duration;

use convoi_core::config::{MaxTokensKey, ProviderKind, VlmProviderEntry, VlmSection};

use crate::error::SetupError;
use crate::secret::{SecretString, load_api_key};

/// Pacing and patience, shared by every provider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowSettings {
    /// Per-request timeout, connect to last byte.
    pub timeout: Duration,
    /// Least time between the starts of two queries.
    pub min_interval: Duration,
    /// Retries of one provider after 429/5xx.
    pub max_retries: u32,
    /// First backoff without `Retry-After`; doubles on each retry.
    pub backoff_initial: Duration,
    /// Longest single wait before a retry.
    pub retry_max_wait: Duration,
}

impl Default for FlowSettings {
    fn default() -> Self {
        Self::from_config(&VlmSection::default())
    }
}

/// Seconds from a validated config value (non-finite or negative become 0).
fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO)
}

impl FlowSettings {
    /// From a validated `[vlm]` section.
    pub fn from_config(v: &VlmSection) -> Self {
        Self {
            timeout: secs(v.timeout_s),
            min_interval: secs(v.min_interval_s),
            max_retries: v.max_retries,
            backoff_initial: secs(v.backoff_initial_s),
            retry_max_wait: secs(v.retry_max_wait_s),
        }
    }
}

/// One provider, ready to use. `Debug` shows the key as `[redacted]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProviderSettings {
    /// Label for logs and results.
    pub label: String,
    /// The API it speaks.
    pub kind: ProviderKind,
    /// Endpoint root without a trailing `/`.
    pub base_url: String,
    /// Model name.
    pub model: String,
    /// The API key, if the endpoint needs one.
    pub api_key: Option<SecretString>,
    /// Most tokens to generate.
    pub max_tokens: u32,
    /// Sampling temperature, if set.
    pub temperature: Option<f64>,
    /// OpenAI only: which field carries `max_tokens`.
    pub max_tokens_key: MaxTokensKey,
}

impl ProviderSettings {
    /// From config entry `index`, reading its key with `env`
    /// (`|n| std::env::var_os(n)` for the process environment).
    pub fn from_config(
        entry: &VlmProviderEntry,
        index: usize,
        env: &dyn Fn(&str) -> Option<OsString>,
    ) -> Result<Self, SetupError> {
        Ok(Self {
            label: entry.label(),
            kind: entry.kind,
            base_url: entry.base_url().to_string(),
            model: entry.model.clone(),
            api_key: load_api_key(entry, index, env)?,
            max_tokens: entry.max_tokens,
            temperature: entry.temperature,
            max_tokens_key: entry.max_tokens_key.unwrap_or_default(),
        })
    }

    /// Every provider of a `[vlm]` section, in order.
    pub fn all_from_config(
        v: &VlmSection,
        env: &dyn Fn(&str) -> Option<OsString>,
    ) -> Result<Vec<Self>, SetupError> {
        v.provider
            .iter()
            .enumerate()
            .map(|(i, e)| Self::from_config(e, i, env))
            .collect()
    }

    /// The URL requests go to.
    pub fn endpoint(&self) -> String {
        match self.kind {
            ProviderKind::Openai => format!("{}/chat/completions", self.base_url),
            ProviderKind::Gemini => format!(
                "{}/v1beta/models/{}:generateContent",
                self.base_url, self.model
            ),
        }
    }
}
