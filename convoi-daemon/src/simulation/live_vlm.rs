//! A real VLM (the `[vlm]` providers over HTTP) answering the simulator's
//! queries: each query runs on its own async runtime thread while the
//! simulation keeps stepping in real time, so the answer arrives after the
//! provider's true latency.

use crate::pipeline::decisions::{AnswerSource, Reply};
use crate::pipeline::reference_task::Answer;
use convoi_vlm::{JpegImage, VlmClient, VlmQuery};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};

/// Why [`LiveVlm::from_config`] could not set the providers up.
#[derive(Debug, thiserror::Error)]
pub enum LiveVlmError {
    /// A provider of `[vlm]` cannot be used (its key is missing, say).
    #[error("setting up [vlm]")]
    Setup(#[source] convoi_vlm::SetupError),
    /// The async runtime the requests run on could not be started.
    #[error("cannot start the VLM's async runtime")]
    Runtime(#[source] std::io::Error),
}

/// The configured providers with the runtime their requests run on.
#[derive(Clone)]
pub struct LiveVlm {
    client: Arc<VlmClient>,
    runtime: Arc<tokio::runtime::Runtime>,
}

impl std::fmt::Debug for LiveVlm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveVlm")
            .field("providers", &self.describe())
            .finish()
    }
}

impl LiveVlm {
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
    pub fn from_config(vlm: &convoi_core::config::VlmSection) -> Result<Self, LiveVlmError> {
        let client = VlmClient::from_config(vlm).map_err(LiveVlmError::Setup)?;
        Self::new(client).map_err(LiveVlmError::Runtime)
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
                let _ = tx.send(Err(format!("marked image: {e}")));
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
                .map_err(|e| e.to_string());
            let _ = tx.send(answer);
        });
        rx
    }
}
