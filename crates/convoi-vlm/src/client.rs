//! The query loop: one query in flight, a minimum interval between queries,
//! failover across the providers, and cancellation by newer queries.

use std::ffi::OsString;
use std::time::Duration;

use convoi_core::config::VlmSection;
use tokio::sync::{Mutex, watch};
use tokio::time::Instant;
use tracing::{info, warn};

use crate::answer::VlmAnswer;
use crate::error::{FailureReason, ProviderFailure, SetupError, VlmError};
use crate::image::JpegImage;
use crate::parse::{MAX_MARKERS, ParseError, parse_answer};
use crate::provider;
use crate::retry::{self, Endpoint};
use crate::settings::{FlowSettings, ProviderSettings};

/// One question to the VLM: the marked image, the prompt, and N.
#[derive(Debug, Clone)]
pub struct VlmQuery {
    /// I^Mark, the number-marked camera image.
    pub image: JpegImage,
    /// T_b, the text prompt (see [`crate::prompt`]).
    pub prompt: String,
    /// N: the image carries markers 1..=N.
    pub markers: u32,
}

/// Asks the configured VLM providers for reference paths.
///
/// Share it (`Arc<VlmClient>`) between the tasks that ask. At most one query
/// is in flight: [`VlmClient::ask`] first supersedes the query in flight (it
/// returns [`VlmError::Superseded`]), then waits for the minimum interval
/// since the previous query started. Dropping the future of `ask` cancels
/// that query too. `ask` needs a tokio runtime with time and I/O enabled.
#[derive(Debug)]
pub struct VlmClient {
    endpoints: Vec<Endpoint>,
    flow: FlowSettings,
    /// When the last query sent its first request; held while a query runs.
    last_start: Mutex<Option<Instant>>,
    /// The number of the newest query; a query that sees a larger one stops.
    newest: watch::Sender<u64>,
}

impl VlmClient {
    /// A client for `providers`, tried in order. No provider is allowed
    /// (every `ask` then fails with [`VlmError::NoProviders`]).
    pub fn new(providers: Vec<ProviderSettings>, flow: FlowSettings) -> Result<Self, SetupError> {
        let endpoints = providers
            .into_iter()
            .enumerate()
            .map(|(i, p)| Endpoint::new(p, &flow, i))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            endpoints,
            flow,
            last_start: Mutex::new(None),
            newest: watch::Sender::new(0),
        })
    }

    /// A client for a validated `[vlm]` section, with keys from the process
    /// environment and `$CREDENTIALS_DIRECTORY`.
    pub fn from_config(v: &VlmSection) -> Result<Self, SetupError> {
        Self::from_config_with_env(v, &|name| std::env::var_os(name))
    }

    /// Like [`VlmClient::from_config`], looking variables up with `env`.
    pub fn from_config_with_env(
        v: &VlmSection,
        env: &dyn Fn(&str) -> Option<OsString>,
    ) -> Result<Self, SetupError> {
        Self::new(
            ProviderSettings::all_from_config(v, env)?,
            FlowSettings::from_config(v),
        )
    }

    /// The providers, in the order they are tried.
    pub fn providers(&self) -> impl Iterator<Item = &ProviderSettings> {
        self.endpoints.iter().map(|e| &e.settings)
    }

    /// The pacing in force.
    pub fn flow(&self) -> &FlowSettings {
        &self.flow
    }

    /// Cancels the query in flight and any waiting for its turn.
    pub fn cancel(&self) {
        self.newest.send_modify(|n| *n += 1);
    }

    /// Asks for a reference path: supersedes the query in flight, waits for
    /// the minimum interval, then tries each provider in order until one
    /// gives an answer with at least one marker on the image.
    pub async fn ask(&self, query: VlmQuery) -> Result<VlmAnswer, VlmError> {
        if query.markers == 0 {
            return Err(VlmError::Markers(ParseError::NoMarkers));
        }
        if query.markers > MAX_MARKERS {
            return Err(VlmError::Markers(ParseError::TooManyMarkers(query.markers)));
        }
        if self.endpoints.is_empty() {
            return Err(VlmError::NoProviders);
        }
        let mut mine = 0;
        self.newest.send_modify(|n| {
            *n += 1;
            mine = *n;
        });
        let mut newest = self.newest.subscribe();
        tokio::select! {
            biased;
            () = superseded(&mut newest, mine) => Err(VlmError::Superseded),
            result = self.run(&query) => result,
        }
    }

    async fn run(&self, query: &VlmQuery) -> Result<VlmAnswer, VlmError> {
        let arrived = Instant::now();
        let mut last_start = self.last_start.lock().await;
        if let Some(prev) = *last_start {
            tokio::time::sleep_until(prev + self.flow.min_interval).await;
        }
        let started = Instant::now();
        *last_start = Some(started);
        let waited = started.duration_since(arrived);

        let mut failovers = Vec::new();
        for ep in &self.endpoints {
            let p = &ep.settings;
            let outcome = match provider::request_body(p, &query.prompt, &query.image) {
                Ok(body) => retry::ask(ep, &self.flow, &body).await,
                Err(e) => Err((
                    FailureReason::Malformed(format!("cannot encode the request: {e}")),
                    0,
                )),
            };
            // The text came from the server: it may echo the key.
            let outcome = outcome.map(|(mut reply, attempts)| {
                if let Some(key) = &p.api_key {
                    reply.text = key.redact_in(&reply.text);
                }
                (reply, attempts)
            });
            let failure = match outcome {
                Ok((reply, attempts)) => match parse_answer(&reply.text, query.markers) {
                    Ok(parsed) => {
                        let answer = VlmAnswer {
                            numbers: parsed.numbers,
                            dropped: parsed.dropped,
                            repeated: parsed.repeated,
                            raw: reply.text,
                            latency: started.elapsed(),
                            waited,
                            usage: reply.usage,
                            provider: p.label.clone(),
                            attempts,
                            failovers,
                        };
                        info!(
                            provider = %answer.provider,
                            latency_ms = ms(answer.latency),
                            numbers = ?answer.numbers,
                            dropped = ?answer.dropped,
                            "VLM answered"
                        );
                        return Ok(answer);
                    }
                    Err(e) => ProviderFailure {
                        provider: p.label.clone(),
                        attempts,
                        reason: FailureReason::Answer(e),
                        raw: Some(reply.text),
                    },
                },
                Err((reason, attempts)) => ProviderFailure {
                    provider: p.label.clone(),
                    attempts,
                    reason,
                    raw: None,
                },
            };
            warn!(provider = %failure.provider, reason = %failure.reason, "VLM provider failed");
            failovers.push(failure);
        }
        Err(VlmError::AllFailed(failovers))
    }
}

fn ms(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}

/// Resolves once a query newer than `mine` has started.
async fn superseded(newest: &mut watch::Receiver<u64>, mine: u64) {
    loop {
        if *newest.borrow_and_update() != mine {
            return;
        }
        if newest.changed().await.is_err() {
            // The client is gone; it cannot start a newer query.
            std::future::pending::<()>().await;
        }
    }
}
