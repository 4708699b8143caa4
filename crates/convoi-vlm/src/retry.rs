//! One provider: HTTP exchanges with a timeout, and retries with backoff on
//! 429 and 5xx, honouring `Retry-After` (seconds form).

use std::time::Duration;

use reqwest::StatusCode;
use reqwest::header::{CONTENT_TYPE, HeaderMap, HeaderName, HeaderValue, RETRY_AFTER};
use tracing::{debug, warn};

use crate::error::{FailureReason, SetupError};
use crate::provider::{self, Reply};
use crate::settings::{FlowSettings, ProviderSettings};
use convoi_core::net::{error_chain, is_loopback_url};

/// Largest response body read, bytes: an answer is a few hundred.
const MAX_BODY_BYTES: usize = 4 * 1024 * 1024;

/// A provider with its HTTP client, URL and auth header.
#[derive(Debug)]
pub(crate) struct Endpoint {
    pub settings: ProviderSettings,
    http: reqwest::Client,
    url: String,
    auth: Option<(HeaderName, HeaderValue)>,
}

impl Endpoint {
    pub(crate) fn new(
        settings: ProviderSettings,
        flow: &FlowSettings,
        index: usize,
    ) -> Result<Self, SetupError> {
        crate::tls::install_provider();
        let mut builder = reqwest::Client::builder()
            .connect_timeout(flow.timeout)
            .user_agent(concat!("convoi/", env!("CARGO_PKG_VERSION")));
        if is_loopback_url(&settings.base_url) {
            // A server on this machine is never behind the site's proxy.
            builder = builder.no_proxy();
        }
        let http = builder.build().map_err(|e| SetupError::Client {
            index,
            message: error_chain(&e),
        })?;
        Ok(Self {
            url: settings.endpoint(),
            auth: provider::auth_header(settings.kind, settings.api_key.as_ref()),
            settings,
            http,
        })
    }
}

/// Asks one provider, retrying on 429/5xx. Returns the reply or why it
/// failed, with the number of HTTP requests sent either way.
pub(crate) async fn ask(
    ep: &Endpoint,
    flow: &FlowSettings,
    body: &[u8],
) -> Result<(Reply, u32), (FailureReason, u32)> {
    let key = ep.settings.api_key.as_ref();
    let mut attempt = 0u32;
    loop {
        attempt += 1;
        debug!(provider = %ep.settings.label, attempt, "sending VLM request");
        let (status, headers, reply) =
            match tokio::time::timeout(flow.timeout, exchange(ep, body.to_vec())).await {
                Err(_) => return Err((FailureReason::Timeout(flow.timeout), attempt)),
                Ok(Err(reason)) => return Err((redacted(reason, ep), attempt)),
                Ok(Ok(r)) => r,
            };
        if status.is_success() {
            return provider::parse_reply(ep.settings.kind, &reply)
                .map(|r| (r, attempt))
                .map_err(|e| (redacted(e, ep), attempt));
        }
        let message = provider::error_message(&reply, key);
        let retryable = status == StatusCode::TOO_MANY_REQUESTS || status.is_server_error();
        if !retryable || attempt > flow.max_retries {
            return Err((
                FailureReason::Status {
                    status: status.as_u16(),
                    message,
                },
                attempt,
            ));
        }
        let wait = match retry_after(&headers) {
            Some(asked) if asked > flow.retry_max_wait => {
                return Err((
                    FailureReason::RetryAfterTooLong {
                        status: status.as_u16(),
                        retry_after: asked,
                        max_wait: flow.retry_max_wait,
                    },
                    attempt,
                ));
            }
            Some(asked) => asked,
            None => backoff(flow, attempt),
        };
        warn!(
            provider = %ep.settings.label,
            status = status.as_u16(),
            error = %message,
            wait_ms = wait.as_millis() as u64,
            "VLM request failed; retrying"
        );
        tokio::time::sleep(wait).await;
    }
}

/// `backoff_initial · 2^(attempt−1)`, at most `retry_max_wait`.
fn backoff(flow: &FlowSettings, attempt: u32) -> Duration {
    let factor = 2u32.saturating_pow(attempt.saturating_sub(1));
    flow.backoff_initial
        .saturating_mul(factor)
        .min(flow.retry_max_wait)
}

/// `Retry-After` in its delay-seconds form; `None` if absent or an HTTP date.
fn retry_after(headers: &HeaderMap) -> Option<Duration> {
    let v = headers.get(RETRY_AFTER)?.to_str().ok()?.trim();
    let secs: f64 = v.parse().ok()?;
    Duration::try_from_secs_f64(secs).ok()
}

/// One request and its whole body.
async fn exchange(
    ep: &Endpoint,
    body: Vec<u8>,
) -> Result<(StatusCode, HeaderMap, Vec<u8>), FailureReason> {
    let mut req = ep
        .http
        .post(&ep.url)
        .header(CONTENT_TYPE, "application/json")
        .body(body);
    if let Some((name, value)) = &ep.auth {
        req = req.header(name, value.clone());
    }
    let mut resp = req.send().await.map_err(transport)?;
    let status = resp.status();
    let headers = resp.headers().clone();
    let mut buf = Vec::new();
    while let Some(chunk) = resp.chunk().await.map_err(transport)? {
        if buf.len() + chunk.len() > MAX_BODY_BYTES {
            return Err(FailureReason::Malformed(format!(
                "response body larger than {MAX_BODY_BYTES} bytes"
            )));
        }
        buf.extend_from_slice(&chunk);
    }
    Ok((status, headers, buf))
}

/// A reqwest error as a reason, without the URL.
fn transport(e: reqwest::Error) -> FailureReason {
    let e = e.without_url();
    let msg = error_chain(&e);
    if e.is_timeout() {
        FailureReason::Transport(format!("timed out: {msg}"))
    } else if e.is_connect() {
        FailureReason::Connect(msg)
    } else {
        FailureReason::Transport(msg)
    }
}

/// Redacts the key from the texts of a reason (they may come from the server).
fn redacted(reason: FailureReason, ep: &Endpoint) -> FailureReason {
    let Some(key) = &ep.settings.api_key else {
        return reason;
    };
    match reason {
        FailureReason::Connect(m) => FailureReason::Connect(key.redact_in(&m)),
        FailureReason::Transport(m) => FailureReason::Transport(key.redact_in(&m)),
        FailureReason::Malformed(m) => FailureReason::Malformed(key.redact_in(&m)),
        FailureReason::NoText(m) => FailureReason::NoText(key.redact_in(&m)),
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let flow = FlowSettings {
            backoff_initial: Duration::from_millis(500),
            retry_max_wait: Duration::from_secs(3),
            ..FlowSettings::default()
        };
        let waits: Vec<_> = (1..=5).map(|a| backoff(&flow, a).as_millis()).collect();
        assert_eq!(waits, [500, 1000, 2000, 3000, 3000]);
        assert_eq!(backoff(&flow, u32::MAX), Duration::from_secs(3));
    }

    #[test]
    fn retry_after_seconds_only() {
        let mut h = HeaderMap::new();
        assert_eq!(retry_after(&h), None);
        h.insert(RETRY_AFTER, HeaderValue::from_static(" 2 "));
        assert_eq!(retry_after(&h), Some(Duration::from_secs(2)));
        h.insert(
            RETRY_AFTER,
            HeaderValue::from_static("Wed, 21 Oct 2015 07:28:00 GMT"),
        );
        assert_eq!(retry_after(&h), None);
        h.insert(RETRY_AFTER, HeaderValue::from_static("-1"));
        assert_eq!(retry_after(&h), None);
    }
}
