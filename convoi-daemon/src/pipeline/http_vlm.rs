//! A real VLM: the `[vlm]` providers over HTTP ([`convoi_vlm::VlmClient`]),
//! as an [`Answerer`]. Each query runs on an async runtime (the daemon's,
//! or one worker thread of its own) while the side keeps going, so the
//! answer arrives after the provider's true latency: on the robot, in the
//! simulator (which then runs in real time) and in a replay (which waits).

use super::answerer::{Answer, AnswerError, AnswerErrorKind, Answerer, PendingAnswer};
use super::decisions::{AnswerSource, Reply};
use super::reference_task::QueryRequest;
use convoi_core::time::Stamp;
use convoi_vlm::{JpegImage, VlmClient, VlmQuery};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// How long a query may wait for its answer: every provider's every
/// attempt at its timeout, the longest back-off, and 5 s to spare (the
/// providers' own timeouts and retries should end it sooner).
pub fn query_deadline(v: &convoi_core::config::VlmSection) -> Duration {
    let attempts = f64::from(v.max_retries + 1) * v.provider.len().max(1) as f64;
    Duration::from_secs_f64(v.timeout_s * attempts + v.retry_max_wait_s + 5.0)
}

/// Why [`HttpVlm::from_config`] could not set the providers up.
#[derive(Debug, thiserror::Error)]
pub enum HttpVlmError {
    /// A provider of `[vlm]` cannot be used (its key is missing, say).
    #[error("setting up [vlm]")]
    Setup(#[source] convoi_vlm::SetupError),
    /// The async runtime the requests run on could not be started.
    #[error("cannot start the VLM's async runtime")]
    Runtime(#[source] std::io::Error),
}

/// The configured providers with the runtime their requests run on.
#[derive(Clone)]
pub struct HttpVlm {
    client: Arc<VlmClient>,
    runtime: Arc<tokio::runtime::Runtime>,
}

impl std::fmt::Debug for HttpVlm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HttpVlm")
            .field("providers", &self.describe())
            .finish()
    }
}

impl HttpVlm {
    /// Wraps `client`; starts one async worker thread for its requests.
    pub fn new(client: VlmClient) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("convoi-vlm")
            .enable_all()
            .build()?;
        Ok(Self::on_runtime(client, Arc::new(runtime)))
    }

    /// The `[vlm]` providers of a platform file, each with its key, on a
    /// runtime of their own (fails when a key is missing; the error names
    /// where it was looked for).
    pub fn from_config(vlm: &convoi_core::config::VlmSection) -> Result<Self, HttpVlmError> {
        let client = VlmClient::from_config(vlm).map_err(HttpVlmError::Setup)?;
        Self::new(client).map_err(HttpVlmError::Runtime)
    }

    /// Wraps `client`; its requests run on `runtime` (the daemon's one runtime).
    pub fn on_runtime(client: VlmClient, runtime: Arc<tokio::runtime::Runtime>) -> Self {
        Self {
            client: Arc::new(client),
            runtime,
        }
    }

    /// The providers' labels, in the order they are tried.
    pub fn describe(&self) -> String {
        self.client
            .providers()
            .map(|p| p.label.clone())
            .collect::<Vec<_>>()
            .join(", then ")
    }

    /// Sends one query; the answer (numbers, or why there is none) arrives
    /// on the returned channel. Dropping the receiver does not cancel it;
    /// [`VlmClient`]'s own timeouts bound it.
    pub fn ask(&self, jpeg: &[u8], prompt: String, markers: u32) -> Receiver<Answer> {
        let (tx, rx) = channel();
        let image = match JpegImage::new(jpeg.to_vec()) {
            Ok(i) => i,
            Err(e) => {
                // The receiver is still held by the caller: a send cannot fail here.
                let _ = tx.send(Err(AnswerError::new(
                    AnswerErrorKind::Image,
                    format!("marked image: {e}"),
                )));
                return rx;
            }
        };
        let client = self.client.clone();
        self.runtime.spawn(async move {
            let answer = client
                .ask(VlmQuery {
                    image,
                    prompt,
                    markers,
                })
                .await
                .map(|a| Reply {
                    source: AnswerSource::from_vlm(&a),
                    numbers: a.numbers,
                })
                .map_err(|e| AnswerError::new(AnswerErrorKind::Provider, e.to_string()));
            let _ = tx.send(answer);
        });
        rx
    }
}

impl Answerer for HttpVlm {
    fn ask(&mut self, request: &QueryRequest, now: Stamp) -> PendingAnswer {
        PendingAnswer::Arriving {
            rx: HttpVlm::ask(
                self,
                &request.jpeg,
                request.prompt.clone(),
                request.table.len() as u32,
            ),
            sent: now,
            wall: Instant::now(),
        }
    }
}
