//! A scripted HTTP/1.1 server on 127.0.0.1 for the provider tests, and helpers.
//!
//! Each connection carries one request; request k gets reply k of the script
//! (the last reply repeats). The server accepts a bounded number of
//! connections and is stopped when dropped.

#![allow(dead_code)]

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use base64::Engine as _;
use convoi_core::config::ProviderKind;
use convoi_vlm::{FlowSettings, JpegImage, ProviderSettings, SecretString, VlmClient, VlmQuery};
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// Most connections one server accepts before it stops.
const MAX_CONNECTIONS: usize = 32;
/// Longest a test may run.
pub const TEST_LIMIT: Duration = Duration::from_secs(60);

/// A test API key; no text this crate prints may contain it.
pub const KEY: &str = "sk-convoi-test-5ecret-8d1f2c";

/// What the server sends for one request.
#[derive(Debug, Clone)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
    /// Wait this long before answering (stops early if the client hangs up).
    pub delay: Duration,
    /// Announce a Content-Length this much larger than the body, then close.
    pub cut_short_by: usize,
}

impl Reply {
    pub fn new(status: u16, body: impl Into<Vec<u8>>) -> Self {
        Self {
            status,
            headers: vec![("Content-Type".into(), "application/json".into())],
            body: body.into(),
            delay: Duration::ZERO,
            cut_short_by: 0,
        }
    }
    pub fn json(status: u16, v: Value) -> Self {
        Self::new(status, v.to_string())
    }
    pub fn header(mut self, name: &str, value: &str) -> Self {
        self.headers.push((name.into(), value.into()));
        self
    }
    pub fn delayed(mut self, d: Duration) -> Self {
        self.delay = d;
        self
    }
    pub fn cut_short(mut self, by: usize) -> Self {
        self.cut_short_by = by;
        self
    }
}

/// What the server received.
#[derive(Debug, Clone)]
pub struct Request {
    pub method: String,
    pub target: String,
    /// Lower-case names.
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
    pub at: Instant,
    /// The client closed the connection before the reply was due.
    pub hung_up: bool,
}

impl Request {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).expect("request body is JSON")
    }
}

pub struct Server {
    pub addr: SocketAddr,
    requests: Arc<Mutex<Vec<Request>>>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Server {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Server {
    pub async fn start(script: Vec<Reply>) -> Server {
        assert!(!script.is_empty());
        let listener = TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind 127.0.0.1");
        let addr = listener.local_addr().expect("local addr");
        let requests = Arc::new(Mutex::new(Vec::new()));
        let recorded = requests.clone();
        let task = tokio::spawn(async move {
            let script = Arc::new(script);
            let next = Arc::new(Mutex::new(0usize));
            for _ in 0..MAX_CONNECTIONS {
                let Ok((sock, _)) = listener.accept().await else {
                    return;
                };
                let (script, next, recorded) = (script.clone(), next.clone(), recorded.clone());
                tokio::spawn(async move {
                    let _ =
                        tokio::time::timeout(TEST_LIMIT, serve(sock, &script, &next, &recorded))
                            .await;
                });
            }
        });
        Server {
            addr,
            requests,
            task,
        }
    }

    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    pub fn requests(&self) -> Vec<Request> {
        self.requests.lock().unwrap().clone()
    }

    /// Waits (bounded) until `n` requests have arrived.
    pub async fn wait_for_requests(&self, n: usize) {
        let deadline = Instant::now() + TEST_LIMIT;
        while self.requests().len() < n {
            assert!(Instant::now() < deadline, "requests never arrived");
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}

async fn serve(
    mut sock: TcpStream,
    script: &[Reply],
    next: &Mutex<usize>,
    recorded: &Mutex<Vec<Request>>,
) {
    let Some(mut req) = read_request(&mut sock).await else {
        return;
    };
    let reply = {
        let mut n = next.lock().unwrap();
        let r = script[(*n).min(script.len() - 1)].clone();
        *n += 1;
        r
    };
    let index = {
        let mut all = recorded.lock().unwrap();
        all.push(req.clone());
        all.len() - 1
    };
    if !reply.delay.is_zero() {
        let mut probe = [0u8; 1];
        tokio::select! {
            _ = tokio::time::sleep(reply.delay) => {}
            r = sock.read(&mut probe) => {
                if matches!(r, Ok(0) | Err(_)) {
                    req.hung_up = true;
                    recorded.lock().unwrap()[index].hung_up = true;
                    return;
                }
            }
        }
    }
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Length: {}\r\nConnection: close\r\n",
        reply.status,
        reason(reply.status),
        reply.body.len() + reply.cut_short_by
    );
    for (n, v) in &reply.headers {
        head.push_str(&format!("{n}: {v}\r\n"));
    }
    head.push_str("\r\n");
    let _ = sock.write_all(head.as_bytes()).await;
    let _ = sock.write_all(&reply.body).await;
    let _ = sock.flush().await;
    let _ = sock.shutdown().await;
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        401 => "Unauthorized",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

async fn read_request(sock: &mut TcpStream) -> Option<Request> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 8192];
    let head_end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        let n = sock.read(&mut chunk).await.ok()?;
        if n == 0 || buf.len() > 1 << 20 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    let mut lines = head.split("\r\n");
    let mut first = lines.next()?.split(' ');
    let method = first.next()?.to_string();
    let target = first.next()?.to_string();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let len: usize = headers
        .iter()
        .find(|(n, _)| n == "content-length")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    let mut body = buf[head_end + 4..].to_vec();
    while body.len() < len {
        let n = sock.read(&mut chunk).await.ok()?;
        if n == 0 {
            return None;
        }
        body.extend_from_slice(&chunk[..n]);
    }
    body.truncate(len);
    Some(Request {
        method,
        target,
        headers,
        body,
        at: Instant::now(),
        hung_up: false,
    })
}

/// A 64 × 48 gradient, JPEG-encoded.
pub fn test_jpeg() -> JpegImage {
    let img = image::RgbImage::from_fn(64, 48, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 5) as u8, 128])
    });
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode_image(&img)
        .expect("encode test JPEG");
    JpegImage::new(out).expect("a JPEG")
}

/// Asserts that base64 `data` decodes to the 64 × 48 test JPEG.
pub fn assert_is_test_jpeg(data: &str) {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(data)
        .expect("image is base64");
    assert!(bytes.starts_with(&[0xFF, 0xD8]), "no SOI marker");
    assert!(bytes.ends_with(&[0xFF, 0xD9]), "no EOI marker");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .expect("image decodes as JPEG");
    assert_eq!((img.width(), img.height()), (64, 48));
}

pub const PROMPT: &str = "You are navigating a robot in this scenario. Pick a list of numbers marked in the image such that the robot stays close to the right wall.";

pub fn query(markers: u32) -> VlmQuery {
    VlmQuery {
        image: test_jpeg(),
        prompt: PROMPT.into(),
        markers,
    }
}

/// Quick pacing for tests: 2 s timeout, no interval, 2 retries, 50 ms backoff.
pub fn fast_flow() -> FlowSettings {
    FlowSettings {
        timeout: Duration::from_secs(2),
        min_interval: Duration::ZERO,
        max_retries: 2,
        backoff_initial: Duration::from_millis(50),
        retry_max_wait: Duration::from_secs(3),
    }
}

pub fn provider(kind: ProviderKind, server: &Server, key: Option<&str>) -> ProviderSettings {
    let (label, base_url, model) = match kind {
        ProviderKind::Openai => ("openai test", format!("{}/v1", server.url()), "gpt-4o"),
        ProviderKind::Gemini => ("gemini test", server.url(), "gemini-2.5-flash"),
    };
    ProviderSettings {
        label: label.into(),
        kind,
        base_url,
        model: model.into(),
        api_key: key.map(SecretString::new),
        max_tokens: 64,
        temperature: Some(0.0),
        max_tokens_key: Default::default(),
    }
}

pub fn client(providers: Vec<ProviderSettings>, flow: FlowSettings) -> VlmClient {
    VlmClient::new(providers, flow).expect("client")
}

/// A well-formed success body carrying `text`.
pub fn ok_body(kind: ProviderKind, text: &str) -> Value {
    match kind {
        ProviderKind::Openai => json!({
            "id": "chatcmpl-test",
            "object": "chat.completion",
            "created": 1_700_000_000,
            "model": "gpt-4o",
            "choices": [{
                "index": 0,
                "message": {"role": "assistant", "content": text},
                "finish_reason": "stop"
            }],
            "usage": {"prompt_tokens": 812, "completion_tokens": 9, "total_tokens": 821}
        }),
        ProviderKind::Gemini => json!({
            "candidates": [{
                "content": {"parts": [{"text": text}], "role": "model"},
                "finishReason": "STOP",
                "index": 0
            }],
            "usageMetadata": {"promptTokenCount": 270, "candidatesTokenCount": 9, "totalTokenCount": 279},
            "modelVersion": "gemini-2.5-flash"
        }),
    }
}

pub fn ok(kind: ProviderKind, text: &str) -> Reply {
    Reply::json(200, ok_body(kind, text))
}

pub const KINDS: [ProviderKind; 2] = [ProviderKind::Openai, ProviderKind::Gemini];

/// Runs `f` under [`TEST_LIMIT`].
pub async fn bounded<T>(f: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(TEST_LIMIT, f)
        .await
        .expect("test took longer than its limit")
}
