//! The Foxglove WebSocket protocol v1 as this server speaks it: the
//! subprotocols it accepts, the JSON messages it sends (`serverInfo`,
//! `advertise`, `status`), the client requests it understands (`subscribe`,
//! `unsubscribe`, and the client's `advertise` and `unadvertise` of the
//! `clientPublish` capability), the binary `Message Data` frame it sends and
//! the binary `Client Message Data` frame it reads.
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

/// The one message encoding clients may publish in (`supportedEncodings`).
pub(crate) const CLIENT_ENCODING: &str = "cdr";

/// `serverInfo`. With `client_publish`, the `clientPublish` capability and
/// `supportedEncodings: ["cdr"]` (the spec sets the encodings only when a
/// client may publish); otherwise no optional capability. `metadata` as
/// given (`ROS_DISTRO` makes Foxglove and Lichtblick treat the data as ROS 2
/// and publish with ROS 2 message definitions).
pub(crate) fn server_info(
    name: &str,
    session_id: &str,
    metadata: &std::collections::BTreeMap<String, String>,
    client_publish: bool,
) -> String {
    let (capabilities, encodings): (&[&str], &[&str]) = if client_publish {
        (&["clientPublish"], &[CLIENT_ENCODING])
    } else {
        (&[], &[])
    };
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": capabilities,
        "supportedEncodings": encodings,
        "metadata": metadata,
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
    Info = 0,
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

/// One channel of a client's `advertise` (Client Advertise).
#[derive(Debug, Deserialize)]
pub(crate) struct ClientChannelRequest {
    /// Chosen by the client; names the channel in its `Client Message Data`.
    pub id: u32,
    pub topic: String,
    pub encoding: String,
    #[serde(rename = "schemaName")]
    pub schema_name: String,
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
    /// Client Advertise (`clientPublish`).
    #[serde(rename = "advertise")]
    Advertise { channels: Vec<ClientChannelRequest> },
    /// Client Unadvertise (`clientPublish`).
    #[serde(rename = "unadvertise")]
    Unadvertise {
        #[serde(rename = "channelIds")]
        channel_ids: Vec<u32>,
    },
}

/// The ops [`parse_request`] parses.
const OPS: [&str; 4] = ["subscribe", "unsubscribe", "advertise", "unadvertise"];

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
    if !OPS.contains(&op.as_str()) {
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

/// A binary frame from a client.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum ClientBinary<'a> {
    /// `Client Message Data`: opcode 0x01, channel id (u32 LE), payload.
    MessageData { channel_id: u32, payload: &'a [u8] },
    /// Another opcode (0x02 is a service call request), or a frame too short
    /// for its opcode; named for the status.
    Unsupported(String),
}

/// Parses a client's binary frame.
pub(crate) fn parse_client_binary(frame: &[u8]) -> ClientBinary<'_> {
    match frame.split_first() {
        Some((0x01, rest)) => match rest.split_first_chunk::<4>() {
            Some((id, payload)) => ClientBinary::MessageData {
                channel_id: u32::from_le_bytes(*id),
                payload,
            },
            None => ClientBinary::Unsupported(format!(
                "a Client Message Data frame of {} bytes (at least 5: opcode and channel id)",
                frame.len()
            )),
        },
        Some((0x02, _)) => ClientBinary::Unsupported("service calls (opcode 0x02)".into()),
        Some((op, _)) => ClientBinary::Unsupported(format!("binary opcode 0x{op:02x}")),
        None => ClientBinary::Unsupported("an empty binary frame".into()),
    }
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
        match parse_request(
            r#"{"op":"advertise","channels":[{"id":3,"topic":"/goal_pose","encoding":"cdr","schemaName":"geometry_msgs/PoseStamped"}]}"#,
        ) {
            Ok(Request::Advertise { channels }) => {
                let c = &channels[0];
                assert_eq!((c.id, c.topic.as_str()), (3, "/goal_pose"));
                assert_eq!(
                    (c.encoding.as_str(), c.schema_name.as_str()),
                    ("cdr", "geometry_msgs/PoseStamped")
                );
            }
            other => panic!("{other:?}"),
        }
        match parse_request(r#"{"op":"unadvertise","channelIds":[3]}"#) {
            Ok(Request::Unadvertise { channel_ids }) => assert_eq!(channel_ids, [3]),
            other => panic!("{other:?}"),
        }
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

    #[test]
    fn client_binary_frames_are_parsed_and_others_named() {
        assert_eq!(
            parse_client_binary(&[0x01, 7, 0, 0, 0, 0xaa, 0xbb]),
            ClientBinary::MessageData {
                channel_id: 7,
                payload: &[0xaa, 0xbb]
            }
        );
        assert_eq!(
            parse_client_binary(&[0x01, 1, 0, 0, 0]),
            ClientBinary::MessageData {
                channel_id: 1,
                payload: &[]
            }
        );
        assert!(
            matches!(parse_client_binary(&[0x01, 1, 0]), ClientBinary::Unsupported(w) if w.contains("3 bytes"))
        );
        assert!(
            matches!(parse_client_binary(&[0x02, 1]), ClientBinary::Unsupported(w) if w.contains("service"))
        );
        assert!(
            matches!(parse_client_binary(&[0x09]), ClientBinary::Unsupported(w) if w.contains("0x09"))
        );
        assert!(matches!(
            parse_client_binary(&[]),
            ClientBinary::Unsupported(_)
        ));
    }

    #[test]
    fn server_info_announces_client_publishing_only_when_offered() {
        let meta =
            std::collections::BTreeMap::from([("ROS_DISTRO".to_string(), "jazzy".to_string())]);
        let off: Value = serde_json::from_str(&server_info("n", "1", &meta, false)).unwrap();
        assert_eq!(off["capabilities"], json!([]));
        assert_eq!(off["supportedEncodings"], json!([]));
        assert_eq!(off["metadata"]["ROS_DISTRO"], "jazzy");
        let on: Value = serde_json::from_str(&server_info("n", "1", &meta, true)).unwrap();
        assert_eq!(on["capabilities"], json!(["clientPublish"]));
        assert_eq!(on["supportedEncodings"], json!(["cdr"]));
    }
}
