//! The Foxglove WebSocket protocol v1 as this server speaks it: the
//! subprotocols it accepts, the JSON messages it sends (`serverInfo`,
//! `advertise`, `status`), the client requests it understands (`subscribe`,
//! `unsubscribe`) and the binary `Message Data` frame.
//!
//! `foxglove.sdk.v1` (what the Foxglove app offers) and the legacy
//! `foxglove.websocket.v1` (Lichtblick, `@foxglove/ws-protocol`'s
//! `FoxgloveClient`) are the same wire format: schemas inline in
//! `advertise`. (foxglove/ws-protocol `docs/spec.md`, removed from the
//! repository in July 2025 but still what both clients speak.)

use serde::Deserialize;
use serde_json::{Value, json};

use crate::queue::{MESSAGE_DATA_HEADER, Queued};

/// The subprotocol of the Foxglove SDK and app.
pub const SUBPROTOCOL_SDK_V1: &str = "foxglove.sdk.v1";
/// The legacy subprotocol of the ws-protocol spec, same wire format.
pub const SUBPROTOCOL_WEBSOCKET_V1: &str = "foxglove.websocket.v1";

/// Picks the subprotocol from a client's `Sec-WebSocket-Protocol` header
/// values: `foxglove.sdk.v1` when offered, else `foxglove.websocket.v1`,
/// else none (the handshake is refused). Tokens match exactly.
pub(crate) fn select_subprotocol<'a>(
    offered: impl IntoIterator<Item = &'a str>,
) -> Option<&'static str> {
    let mut legacy = false;
    for token in offered.into_iter().flat_map(|v| v.split(',')) {
        match token.trim() {
            SUBPROTOCOL_SDK_V1 => return Some(SUBPROTOCOL_SDK_V1),
            SUBPROTOCOL_WEBSOCKET_V1 => legacy = true,
            _ => {}
        }
    }
    legacy.then_some(SUBPROTOCOL_WEBSOCKET_V1)
}

/// A channel as `advertise` describes it.
#[derive(Debug)]
pub(crate) struct ChannelInfo<'a> {
    pub id: u64,
    pub topic: &'a str,
    pub encoding: &'a str,
    pub schema_name: &'a str,
    pub schema_encoding: &'a str,
    /// Text schemas only (`ros2msg`, `jsonschema`), so sent as they are.
    pub schema: &'a str,
}

/// `serverInfo`: no optional capabilities (no client publishing).
pub(crate) fn server_info(name: &str, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {},
        "sessionId": session_id,
    })
    .to_string()
}

/// `advertise` of `channels`.
pub(crate) fn advertise<'a>(channels: impl IntoIterator<Item = ChannelInfo<'a>>) -> String {
    let channels: Vec<Value> = channels
        .into_iter()
        .map(|c| {
            json!({
                "id": c.id,
                "topic": c.topic,
                "encoding": c.encoding,
                "schemaName": c.schema_name,
                "schemaEncoding": c.schema_encoding,
                "schema": c.schema,
            })
        })
        .collect();
    json!({ "op": "advertise", "channels": channels }).to_string()
}

/// Status levels of the protocol.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Level {
    Warning = 1,
    Error = 2,
}

/// A `status` message.
pub(crate) fn status(level: Level, message: &str) -> String {
    json!({ "op": "status", "level": level as u8, "message": message }).to_string()
}

/// One subscription of a `subscribe` request.
#[derive(Debug, Deserialize)]
pub(crate) struct Subscription {
    pub id: u32,
    #[serde(rename = "channelId")]
    pub channel_id: u64,
}

/// The client requests this server understands.
#[derive(Debug, Deserialize)]
#[serde(tag = "op")]
pub(crate) enum Request {
    #[serde(rename = "subscribe")]
    Subscribe { subscriptions: Vec<Subscription> },
    #[serde(rename = "unsubscribe")]
    Unsubscribe {
        #[serde(rename = "subscriptionIds")]
        subscription_ids: Vec<u32>,
    },
}

/// A client text frame that is not a request this server serves.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum BadRequest {
    /// Not a JSON object with a string `op`.
    NotJson(String),
    /// An op this server does not offer (client publishing, parameters, …).
    Unsupported(String),
    /// A known op whose fields are wrong.
    Malformed { op: String, error: String },
}

impl std::fmt::Display for BadRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BadRequest::NotJson(e) => write!(f, "not a JSON object with an \"op\": {e}"),
            BadRequest::Unsupported(op) => {
                write!(f, "op \"{op}\" is not supported by this server")
            }
            BadRequest::Malformed { op, error } => write!(f, "bad \"{op}\": {error}"),
        }
    }
}

/// Parses a client text frame. Names in the error are cut to 200 characters.
pub(crate) fn parse_request(text: &str) -> Result<Request, BadRequest> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| BadRequest::NotJson(cut(&e.to_string())))?;
    let Some(op) = value.get("op").and_then(Value::as_str).map(cut) else {
        return Err(BadRequest::NotJson("no string \"op\"".into()));
    };
    if op != "subscribe" && op != "unsubscribe" {
        return Err(BadRequest::Unsupported(op));
    }
    serde_json::from_value(value).map_err(|e| BadRequest::Malformed {
        op,
        error: cut(&e.to_string()),
    })
}

/// `text` cut to 200 characters, with its length when cut.
pub(crate) fn cut(text: &str) -> String {
    const MAX: usize = 200;
    match text.char_indices().nth(MAX) {
        None => text.to_owned(),
        Some((end, _)) => format!("{}… ({} bytes)", &text[..end], text.len()),
    }
}

/// The binary `Message Data` frame of `message`: opcode 0x01, subscription id
/// (u32 LE), log time (u64 LE, ns), payload.
pub(crate) fn message_data(message: &Queued) -> Vec<u8> {
    let mut frame = Vec::with_capacity(MESSAGE_DATA_HEADER + message.payload.len());
    frame.push(0x01);
    frame.extend_from_slice(&message.subscription_id.to_le_bytes());
    frame.extend_from_slice(&message.log_time.to_le_bytes());
    frame.extend_from_slice(&message.payload);
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sdk_subprotocol_is_preferred_and_others_are_refused() {
        assert_eq!(
            select_subprotocol(["foxglove.websocket.v1, foxglove.sdk.v1"]),
            Some(SUBPROTOCOL_SDK_V1)
        );
        assert_eq!(
            select_subprotocol(["foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_WEBSOCKET_V1)
        );
        assert_eq!(select_subprotocol(["foxglove.sdk.v1.1"]), None);
        assert_eq!(select_subprotocol(["foxglove.sdk.v11", "chat"]), None);
        assert_eq!(select_subprotocol([]), None);
    }

    #[test]
    fn requests_are_parsed_and_bad_ones_named() {
        match parse_request(r#"{"op":"subscribe","subscriptions":[{"id":4,"channelId":2}]}"#) {
            Ok(Request::Subscribe { subscriptions }) => {
                assert_eq!((subscriptions[0].id, subscriptions[0].channel_id), (4, 2));
            }
            other => panic!("{other:?}"),
        }
        match parse_request(r#"{"op":"unsubscribe","subscriptionIds":[4]}"#) {
            Ok(Request::Unsubscribe { subscription_ids }) => assert_eq!(subscription_ids, [4]),
            other => panic!("{other:?}"),
        }
        assert!(matches!(parse_request("[1"), Err(BadRequest::NotJson(_))));
        assert_eq!(
            parse_request(r#"{"op":"getParameters"}"#).err(),
            Some(BadRequest::Unsupported("getParameters".into()))
        );
        let long = format!(r#"{{"op":"{}"}}"#, "x".repeat(5000));
        let e = parse_request(&long).err().map(|e| e.to_string());
        assert!(e.as_deref().is_some_and(|e| e.len() < 300), "{e:?}");
        assert!(matches!(
            parse_request(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]}"#),
            Err(BadRequest::Malformed { .. })
        ));
    }
}
