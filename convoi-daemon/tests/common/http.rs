//! A one-file HTTP server on 127.0.0.1 that plays a VLM provider in tests.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A server that answers `count` requests with `status` and `body`, then
/// stops; it gives up after 30 s (see [`serve_for`]). Each request's head and body is sent back.
pub fn serve(
    status: u16,
    body: String,
    count: usize,
) -> (String, mpsc::Receiver<(String, String)>) {
    serve_for(status, body, count, Duration::from_secs(30))
}

/// [`serve`] that gives up after `limit`.
pub fn serve_for(
    status: u16,
    body: String,
    count: usize,
    limit: Duration,
) -> (String, mpsc::Receiver<(String, String)>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1");
    let url = format!("http://{}", listener.local_addr().expect("addr"));
    listener.set_nonblocking(true).expect("nonblocking");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let deadline = Instant::now() + limit;
        let mut served = 0;
        while served < count && Instant::now() < deadline {
            match listener.accept() {
                Ok((sock, _)) => {
                    served += 1;
                    if let Some(req) = answer(sock, status, &body) {
                        let _ = tx.send(req);
                    }
                }
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    });
    (url, rx)
}

fn answer(mut sock: TcpStream, status: u16, body: &str) -> Option<(String, String)> {
    sock.set_nonblocking(false).ok()?;
    sock.set_read_timeout(Some(Duration::from_secs(10))).ok()?;
    let mut buf = Vec::new();
    let mut chunk = [0u8; 65536];
    let head_end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        let n = sock.read(&mut chunk).ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    let len: usize = head
        .lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(n, _)| n.trim().eq_ignore_ascii_case("content-length"))
        .and_then(|(_, v)| v.trim().parse().ok())
        .unwrap_or(0);
    let mut req_body = buf[head_end + 4..].to_vec();
    while req_body.len() < len {
        let n = sock.read(&mut chunk).ok()?;
        if n == 0 {
            return None;
        }
        req_body.extend_from_slice(&chunk[..n]);
    }
    let reply = format!(
        "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    sock.write_all(reply.as_bytes()).ok()?;
    Some((head, String::from_utf8_lossy(&req_body).into_owned()))
}

pub fn openai_body(text: &str) -> String {
    serde_json::json!({
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 812, "completion_tokens": 9, "total_tokens": 821}
    })
    .to_string()
}
