//! A small blocking Foxglove WebSocket client for the tests: JSON text
//! frames for `serverInfo`, `advertise` and `subscribe`, binary `Message
//! Data` frames (opcode 0x01). Every read has a timeout and every loop a
//! count bound. The socket is only read inside a call, so a client that is
//! not called is a client that does not read.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::{self, Message};
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

/// The subprotocol the SDK negotiates, with inline schemas in `advertise`.
pub const SDK_V1: &str = "foxglove.sdk.v1";

/// At most this many frames are looked at while waiting for one.
const MAX_FRAMES_PER_WAIT: usize = 10_000;

/// A frame from the server.
#[derive(Debug)]
pub enum Frame {
    /// A JSON text frame.
    Json(Value),
    /// A binary frame.
    Binary(Vec<u8>),
    /// The server closed the connection (close frame or end of stream).
    Closed,
}

/// A decoded binary `Message Data` frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageData {
    /// The client's subscription id.
    pub subscription_id: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// The message bytes.
    pub payload: Vec<u8>,
}

/// A connected client with its own current-thread runtime.
pub struct Client {
    rt: tokio::runtime::Runtime,
    ws: WebSocketStream<MaybeTlsStream<TcpStream>>,
    /// The subprotocol the server chose.
    pub subprotocol: Option<String>,
}

impl Client {
    /// Connects to `ws://addr` offering `subprotocols` (no header when none);
    /// fails as the handshake does.
    pub fn connect(addr: SocketAddr, subprotocols: &[&str]) -> Result<Client, tungstenite::Error> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("test runtime");
        let mut request = format!("ws://{addr}").into_client_request()?;
        if !subprotocols.is_empty() {
            let offered = HeaderValue::from_str(&subprotocols.join(", ")).expect("header value");
            request
                .headers_mut()
                .insert("Sec-WebSocket-Protocol", offered);
        }
        let (ws, response) = rt.block_on(async {
            tokio::time::timeout(
                Duration::from_secs(10),
                tokio_tungstenite::connect_async(request),
            )
            .await
            .map_err(|_| tungstenite::Error::Io(std::io::Error::other("connect timed out")))?
        })?;
        let subprotocol = response
            .headers()
            .get("sec-websocket-protocol")
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned);
        Ok(Client {
            rt,
            ws,
            subprotocol,
        })
    }

    /// Connects offering `foxglove.sdk.v1`, checks the server chose it and
    /// reads `serverInfo`, which is returned.
    pub fn connect_sdk_v1(addr: SocketAddr) -> (Client, Value) {
        let mut client = Client::connect(addr, &[SDK_V1]).expect("connect");
        assert_eq!(
            client.subprotocol.as_deref(),
            Some(SDK_V1),
            "negotiated subprotocol"
        );
        let info = client.expect_op("serverInfo", Duration::from_secs(10));
        (client, info)
    }

    /// The next frame, or `None` if none came within `timeout`. Pings and
    /// pongs are skipped (tungstenite answers pings itself).
    pub fn next_frame(&mut self, timeout: Duration) -> Option<Frame> {
        let deadline = Instant::now() + timeout;
        for _ in 0..MAX_FRAMES_PER_WAIT {
            let left = deadline.checked_duration_since(Instant::now())?;
            let Client { rt, ws, .. } = self;
            let next = rt.block_on(async { tokio::time::timeout(left, ws.next()).await });
            let message = match next {
                Err(_) => return None,
                Ok(None) => return Some(Frame::Closed),
                Ok(Some(Err(e))) => panic!("websocket read failed: {e}"),
                Ok(Some(Ok(m))) => m,
            };
            match message {
                Message::Text(text) => {
                    let value = serde_json::from_str(text.as_str()).expect("text frame is JSON");
                    return Some(Frame::Json(value));
                }
                Message::Binary(bytes) => return Some(Frame::Binary(bytes.to_vec())),
                Message::Close(_) => return Some(Frame::Closed),
                Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
            }
        }
        panic!("more than {MAX_FRAMES_PER_WAIT} control frames in a row");
    }

    /// Reads text frames until one has `"op": op`; panics on a binary frame,
    /// a close, or when none came within `timeout`. Other ops are skipped.
    pub fn expect_op(&mut self, op: &str, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        for _ in 0..MAX_FRAMES_PER_WAIT {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next_frame(left) {
                None => panic!("no {op} within {timeout:?}"),
                Some(Frame::Json(v)) if v["op"] == op => return v,
                Some(Frame::Json(_)) => continue,
                Some(other) => panic!("waiting for {op}, got {other:?}"),
            }
        }
        panic!("no {op} in {MAX_FRAMES_PER_WAIT} frames");
    }

    /// Reads `advertise` messages until one advertises `topic`, returning
    /// that channel; every channel seen on the way is passed to `seen`.
    pub fn expect_channel(
        &mut self,
        topic: &str,
        timeout: Duration,
        mut seen: impl FnMut(&Value),
    ) -> Value {
        let deadline = Instant::now() + timeout;
        for _ in 0..MAX_FRAMES_PER_WAIT {
            let left = deadline.saturating_duration_since(Instant::now());
            let advertise = self.expect_op("advertise", left);
            let channels = advertise["channels"]
                .as_array()
                .expect("advertise has channels");
            for channel in channels {
                seen(channel);
            }
            if let Some(channel) = channels.iter().find(|c| c["topic"] == topic) {
                return channel.clone();
            }
        }
        panic!("no advertise of {topic} in {MAX_FRAMES_PER_WAIT} frames");
    }

    /// Sends `subscribe` for one channel.
    pub fn subscribe(&mut self, subscription_id: u32, channel_id: u64) {
        let msg = json!({
            "op": "subscribe",
            "subscriptions": [{ "id": subscription_id, "channelId": channel_id }],
        });
        self.send_text(&msg.to_string());
    }

    /// Sends a text frame as it is (requests the server may refuse).
    pub fn send_text(&mut self, text: &str) {
        let Client { rt, ws, .. } = self;
        rt.block_on(async {
            tokio::time::timeout(Duration::from_secs(10), ws.send(Message::text(text))).await
        })
        .expect("text frame sent in time")
        .expect("text frame sent");
    }

    /// Sends a binary frame as it is (`Client Message Data` and others).
    pub fn send_binary(&mut self, bytes: &[u8]) {
        let Client { rt, ws, .. } = self;
        rt.block_on(async {
            tokio::time::timeout(
                Duration::from_secs(10),
                ws.send(Message::binary(bytes.to_vec())),
            )
            .await
        })
        .expect("binary frame sent in time")
        .expect("binary frame sent");
    }

    /// The next `Message Data` frame within `timeout`, skipping text frames;
    /// `None` on timeout. Panics on a close or another binary opcode.
    pub fn next_message_data(&mut self, timeout: Duration) -> Option<MessageData> {
        let deadline = Instant::now() + timeout;
        for _ in 0..MAX_FRAMES_PER_WAIT {
            let left = deadline.checked_duration_since(Instant::now())?;
            match self.next_frame(left)? {
                Frame::Json(_) => continue,
                Frame::Binary(bytes) => return Some(decode_message_data(&bytes)),
                Frame::Closed => panic!("server closed while waiting for message data"),
            }
        }
        panic!("no message data in {MAX_FRAMES_PER_WAIT} frames");
    }
}

/// Decodes a binary frame that must be `Message Data`: opcode 0x01, u32 LE
/// subscription id, u64 LE log time, payload.
pub fn decode_message_data(frame: &[u8]) -> MessageData {
    assert!(
        frame.len() >= 13,
        "message data frame too short: {} bytes",
        frame.len()
    );
    assert_eq!(frame[0], 0x01, "binary opcode");
    let subscription_id = u32::from_le_bytes(frame[1..5].try_into().expect("4 bytes"));
    let log_time = u64::from_le_bytes(frame[5..13].try_into().expect("8 bytes"));
    MessageData {
        subscription_id,
        log_time,
        payload: frame[13..].to_vec(),
    }
}

/// The channel id of an advertised channel.
pub fn channel_id(channel: &Value) -> u64 {
    channel["id"].as_u64().expect("channel id")
}
