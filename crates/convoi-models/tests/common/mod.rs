//! A file server on 127.0.0.1 for the download tests: serves one body, with
//! Range support or not, per-request behaviour from a script (the last entry
//! repeats), and a log of what each request asked for and what was sent.
//! It accepts a bounded number of connections and stops when dropped.

#![allow(dead_code)]

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// Most connections one server accepts before it stops.
const MAX_CONNECTIONS: usize = 16;
/// Longest one connection is served.
pub const TEST_LIMIT: Duration = Duration::from_secs(30);

/// What the server does for one request.
#[derive(Debug, Clone)]
pub enum Mode {
    /// Serve the body; honour `Range: bytes=N-` with 206 (416 past the end).
    Serve,
    /// Serve the whole body with 200, whatever the Range header says.
    IgnoreRange,
    /// Answer with this status and an empty body.
    Status(u16),
    /// Announce the whole body, send this many bytes, then close the connection.
    CutAt(usize),
    /// Announce the whole body, send this many bytes, then stall (until the client gives up).
    StallAt(usize),
    /// Serve the whole body with 200 and no Content-Length (connection close ends it).
    NoLength,
}

/// One request as the server saw it.
#[derive(Debug, Clone)]
pub struct Served {
    /// The request target (path).
    pub target: String,
    /// The Range header, if any.
    pub range: Option<String>,
    /// The status sent.
    pub status: u16,
    /// Body bytes sent.
    pub sent: usize,
}

pub struct Server {
    pub addr: SocketAddr,
    log: Arc<Mutex<Vec<Served>>>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Server {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Server {
    pub async fn start(body: Vec<u8>, script: Vec<Mode>) -> Server {
        assert!(!script.is_empty());
        let listener = TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind 127.0.0.1");
        let addr = listener.local_addr().expect("local addr");
        let log = Arc::new(Mutex::new(Vec::new()));
        let recorded = log.clone();
        let task = tokio::spawn(async move {
            let body = Arc::new(body);
            for k in 0..MAX_CONNECTIONS {
                let Ok((sock, _)) = listener.accept().await else {
                    return;
                };
                let mode = script[k.min(script.len() - 1)].clone();
                let (body, recorded) = (body.clone(), recorded.clone());
                tokio::spawn(async move {
                    let _ =
                        tokio::time::timeout(TEST_LIMIT, serve(sock, &body, mode, &recorded)).await;
                });
            }
        });
        Server { addr, log, task }
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}/{path}", self.addr)
    }

    pub fn log(&self) -> Vec<Served> {
        self.log.lock().unwrap().clone()
    }
}

/// Reads the request head (bounded); returns (target, lower-case headers).
async fn read_head(sock: &mut TcpStream) -> Option<(String, Vec<(String, String)>)> {
    let mut buf = Vec::new();
    let mut piece = [0u8; 1024];
    while !buf.windows(4).any(|w| w == b"\r\n\r\n") {
        if buf.len() > 16 * 1024 {
            return None;
        }
        let n = sock.read(&mut piece).await.ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&piece[..n]);
    }
    let text = String::from_utf8_lossy(&buf).to_string();
    let mut lines = text.split("\r\n");
    let target = lines.next()?.split(' ').nth(1)?.to_string();
    let headers = lines
        .take_while(|l| !l.is_empty())
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    Some((target, headers))
}

async fn serve(mut sock: TcpStream, body: &[u8], mode: Mode, log: &Mutex<Vec<Served>>) {
    let Some((target, headers)) = read_head(&mut sock).await else {
        return;
    };
    let range = headers
        .iter()
        .find(|(n, _)| n == "range")
        .map(|(_, v)| v.clone());
    let start = range
        .as_deref()
        .and_then(|r| r.strip_prefix("bytes="))
        .and_then(|r| r.strip_suffix('-'))
        .and_then(|n| n.parse::<usize>().ok());
    let len = body.len();
    let (status, extra, content, announced, stall) = match mode {
        Mode::Status(s) => (s, String::new(), &body[..0], Some(0), false),
        Mode::Serve => match start {
            Some(s) if s >= len => (
                416,
                format!("Content-Range: bytes */{len}\r\n"),
                &body[..0],
                Some(0),
                false,
            ),
            Some(s) => (
                206,
                format!("Content-Range: bytes {s}-{}/{len}\r\n", len - 1),
                &body[s..],
                Some(len - s),
                false,
            ),
            None => (200, String::new(), body, Some(len), false),
        },
        Mode::IgnoreRange => (200, String::new(), body, Some(len), false),
        Mode::CutAt(n) => (200, String::new(), &body[..n.min(len)], Some(len), false),
        Mode::StallAt(n) => (200, String::new(), &body[..n.min(len)], Some(len), true),
        Mode::NoLength => (200, String::new(), body, None, false),
    };
    let mut head =
        format!("HTTP/1.1 {status} X\r\nConnection: close\r\nAccept-Ranges: bytes\r\n{extra}");
    if let Some(n) = announced {
        head.push_str(&format!("Content-Length: {n}\r\n"));
    }
    head.push_str("\r\n");
    log.lock().unwrap().push(Served {
        target,
        range,
        status,
        sent: content.len(),
    });
    if sock.write_all(head.as_bytes()).await.is_err() {
        return;
    }
    let _ = sock.write_all(content).await;
    let _ = sock.flush().await;
    if stall {
        tokio::time::sleep(TEST_LIMIT).await;
    }
    let _ = sock.shutdown().await;
}
