//! convoi-live against a real Foxglove WebSocket client on 127.0.0.1:
//! handshake, `serverInfo`, `advertise`, `subscribe`, binary `Message Data`,
//! and a viewer that stops reading.

mod foxglove_client;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use convoi_live::{LiveError, LiveServer};
use foxglove_client::{Client, Frame, MessageData, channel_id};

const WAIT: Duration = Duration::from_secs(10);
const STRING_TYPE: &str = "std_msgs/msg/String";
const STRING_DEFINITION: &str = "# A plain string.\nstring data\n";

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

/// std_msgs/msg/String as CDR, by hand: encapsulation header (CDR little
/// endian), u32 length counting the NUL, the bytes, the NUL.
fn cdr_string(s: &str) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    let len = u32::try_from(s.len() + 1).expect("short string");
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    out.push(0);
    out
}

/// The inverse of [`cdr_string`], checking every byte it reads.
fn decode_cdr_string(cdr: &[u8]) -> String {
    assert_eq!(
        cdr.get(..4),
        Some(&[0x00, 0x01, 0x00, 0x00][..]),
        "CDR_LE encapsulation"
    );
    let len = u32::from_le_bytes(cdr[4..8].try_into().expect("length")) as usize;
    assert_eq!(cdr.len(), 8 + len, "length covers the rest of the message");
    assert_eq!(cdr[8 + len - 1], 0, "NUL-terminated");
    String::from_utf8(cdr[8..8 + len - 1].to_vec()).expect("UTF-8")
}

/// Calls `publish` then waits briefly for a message, until one arrives:
/// a subscription takes effect asynchronously on the server, and the
/// protocol has no acknowledgement of it. Bounded in count and time.
fn publish_until_received(client: &mut Client, mut publish: impl FnMut(u32)) -> MessageData {
    let deadline = Instant::now() + WAIT;
    for attempt in 0..500 {
        publish(attempt);
        if let Some(message) = client.next_message_data(Duration::from_millis(20)) {
            return message;
        }
        assert!(Instant::now() < deadline, "no message data within {WAIT:?}");
    }
    panic!("no message data after 500 publishes");
}

/// Waits until the server counts `n` clients (bounded).
fn wait_for_clients(server: &LiveServer, n: usize) {
    let deadline = Instant::now() + WAIT;
    while server.clients() != n {
        assert!(
            Instant::now() < deadline,
            "server has {} clients, not {n}",
            server.clients()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn cdr_channel_is_advertised_with_its_ros2msg_schema_and_delivers_the_published_bytes() {
    let server = LiveServer::start(loopback(), "convoi test").expect("start");
    assert_ne!(
        server.local_addr().port(),
        0,
        "port 0 is resolved to the bound port"
    );
    assert_eq!(server.clients(), 0);
    // The channel exists before the client comes: it is in the first advertise.
    server.publish_cdr(
        "/chatter",
        STRING_TYPE,
        STRING_DEFINITION,
        1,
        &cdr_string("nobody listens"),
    );

    let (mut client, info) = Client::connect_sdk_v1(server.local_addr());
    assert_eq!(info["name"], "convoi test");
    wait_for_clients(&server, 1);
    let channel = client.expect_channel("/chatter", WAIT, |_| {});
    assert_eq!(channel["encoding"], "cdr");
    assert_eq!(channel["schemaName"], STRING_TYPE);
    assert_eq!(channel["schemaEncoding"], "ros2msg");
    assert_eq!(channel["schema"], STRING_DEFINITION);

    client.subscribe(7, channel_id(&channel));
    let log_time = 1_700_000_000_123_456_789;
    let cdr = cdr_string("hello convoi");
    let got = publish_until_received(&mut client, |_| {
        server.publish_cdr("/chatter", STRING_TYPE, STRING_DEFINITION, log_time, &cdr);
    });
    assert_eq!(got.subscription_id, 7);
    assert_eq!(got.log_time, log_time);
    assert_eq!(got.payload, cdr);
    assert_eq!(decode_cdr_string(&got.payload), "hello convoi");
}

#[test]
fn json_channel_is_advertised_with_its_json_schema_and_delivers_the_published_bytes() {
    let server = LiveServer::start(loopback(), "convoi json").expect("start");
    let (mut client, _info) = Client::connect_sdk_v1(server.local_addr());
    let schema =
        r#"{"type":"object","properties":{"action":{"type":"string"},"speed":{"type":"number"}}}"#;
    // Created after the client connected: advertised to it then.
    server.publish_json(
        "/decision",
        "convoi.Decision",
        schema,
        5,
        br#"{"action":"none","speed":0}"#,
    );
    let channel = client.expect_channel("/decision", WAIT, |_| {});
    assert_eq!(channel["encoding"], "json");
    assert_eq!(channel["schemaName"], "convoi.Decision");
    assert_eq!(channel["schemaEncoding"], "jsonschema");
    assert_eq!(channel["schema"], schema);

    client.subscribe(3, channel_id(&channel));
    let json = br#"{"action":"stop","speed":0.25}"#;
    let got = publish_until_received(&mut client, |_| {
        server.publish_json("/decision", "convoi.Decision", schema, 42, json);
    });
    assert_eq!(got.subscription_id, 3);
    assert_eq!(got.log_time, 42);
    assert_eq!(got.payload, json);
    let value: serde_json::Value = serde_json::from_slice(&got.payload).expect("payload is JSON");
    assert_eq!(value["action"], "stop");
    assert_eq!(value["speed"], 0.25);
}

const BLOB_TYPE: &str = "convoi_test/msg/Blob";
const BLOB_DEFINITION: &str = "uint8[] data\n";
const BLOB_BYTES: usize = 100_000;
const FLOOD: u64 = 5000;
/// Log time = BASE + message number, so a received message says which it was.
const BASE: u64 = 1_000_000_000;

/// Message `n` of [`BLOB_TYPE`], 100 kB: CDR header, u32 length, data whose
/// first 8 bytes are `n` and the rest `n as u8`.
fn blob(n: u64) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    out.extend_from_slice(&u32::try_from(BLOB_BYTES).expect("fits").to_le_bytes());
    let mut data = vec![n as u8; BLOB_BYTES];
    data[..8].copy_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&data);
    out
}

#[test]
fn a_client_that_stops_reading_neither_blocks_publishing_nor_the_next_client() {
    let server = Arc::new(LiveServer::start(loopback(), "convoi flood").expect("start"));
    server.publish_cdr("/blob", BLOB_TYPE, BLOB_DEFINITION, BASE, &blob(0));

    // The stalled client: subscribed (proven by one message), then never read.
    let (mut stalled, _) = Client::connect_sdk_v1(server.local_addr());
    let channel = stalled.expect_channel("/blob", WAIT, |_| {});
    stalled.subscribe(1, channel_id(&channel));
    let first = publish_until_received(&mut stalled, |_| {
        server.publish_cdr("/blob", BLOB_TYPE, BLOB_DEFINITION, BASE, &blob(0));
    });
    assert_eq!((first.subscription_id, first.log_time), (1, BASE));
    // Drain what the confirmation loop may have queued beyond the first.
    for _ in 0..1000 {
        if stalled
            .next_message_data(Duration::from_millis(200))
            .is_none()
        {
            break;
        }
    }

    // 5000 × 100 kB from another plain thread; the test waits a bounded time.
    let (done_tx, done_rx) = mpsc::channel();
    let publisher = {
        let server = server.clone();
        std::thread::spawn(move || {
            let started = Instant::now();
            let mut published = 0u64;
            for n in 1..=FLOOD {
                server.publish_cdr("/blob", BLOB_TYPE, BLOB_DEFINITION, BASE + n, &blob(n));
                published += 1;
            }
            let _ = done_tx.send((published, started.elapsed()));
        })
    };
    let (published, took) = done_rx
        .recv_timeout(Duration::from_secs(20))
        .expect("5000 publishes to a stalled client finish within 20 s");
    assert_eq!(published, FLOOD);
    publisher.join().expect("publisher thread");
    eprintln!("published {FLOOD} × {BLOB_BYTES} B with a stalled client in {took:?}");
    assert_eq!(
        server.clients(),
        1,
        "a full data queue drops messages, not the client"
    );

    // A second client is served while the first still stalls.
    let (mut second, _) = Client::connect_sdk_v1(server.local_addr());
    wait_for_clients(&server, 2);
    let channel = second.expect_channel("/blob", WAIT, |_| {});
    second.subscribe(2, channel_id(&channel));
    let mut last_sent = BASE + FLOOD;
    let got = publish_until_received(&mut second, |attempt| {
        last_sent = BASE + 10_000 + u64::from(attempt);
        server.publish_cdr(
            "/blob",
            BLOB_TYPE,
            BLOB_DEFINITION,
            last_sent,
            &blob(last_sent - BASE),
        );
    });
    assert_eq!(got.subscription_id, 2);
    assert!(
        got.log_time >= BASE + 10_000,
        "second client gets messages published after it subscribed"
    );
    assert_eq!(got.payload, blob(got.log_time - BASE));

    // The stalled client now reads: it lost the older messages, kept order,
    // and its queue ends with the newest message published.
    let sent_since_stall = FLOOD + (last_sent - BASE - 10_000 + 1);
    let mut received = 0u64;
    let mut last_log_time = BASE;
    let deadline = Instant::now() + Duration::from_secs(60);
    while let Some(message) = stalled.next_message_data(Duration::from_secs(3)) {
        assert!(
            Instant::now() < deadline,
            "stalled client still draining after 60 s"
        );
        assert!(received <= sent_since_stall, "more messages than were sent");
        assert_eq!(message.subscription_id, 1);
        assert!(message.log_time > last_log_time, "in order, no duplicates");
        assert_eq!(message.payload, blob(message.log_time - BASE));
        last_log_time = message.log_time;
        received += 1;
    }
    eprintln!("stalled client got {received} of {sent_since_stall} messages after it resumed");
    assert!(received > 0, "the stalled client's queue kept messages");
    assert!(received < sent_since_stall, "a full queue dropped messages");
    assert_eq!(
        last_log_time, last_sent,
        "the newest message survived the drops"
    );
}

#[test]
fn servers_do_not_share_channels() {
    let a = LiveServer::start(loopback(), "a").expect("start a");
    let b = LiveServer::start(loopback(), "b").expect("start b");
    a.publish_cdr(
        "/only_a",
        STRING_TYPE,
        STRING_DEFINITION,
        1,
        &cdr_string("a"),
    );
    let (mut client, _) = Client::connect_sdk_v1(b.local_addr());
    b.publish_cdr(
        "/only_b",
        STRING_TYPE,
        STRING_DEFINITION,
        1,
        &cdr_string("b"),
    );
    let mut topics = Vec::new();
    client.expect_channel("/only_b", WAIT, |c| topics.push(c["topic"].clone()));
    assert_eq!(
        topics,
        vec![serde_json::json!("/only_b")],
        "b advertises only its own channel"
    );
}

#[test]
fn a_topic_keeps_the_type_of_its_first_message() {
    let server = LiveServer::start(loopback(), "types").expect("start");
    let (mut client, _) = Client::connect_sdk_v1(server.local_addr());
    server.publish_cdr(
        "/t",
        STRING_TYPE,
        STRING_DEFINITION,
        1,
        &cdr_string("first"),
    );
    let mut advertised = 0;
    let channel = client.expect_channel("/t", WAIT, |c| {
        advertised += usize::from(c["topic"] == "/t")
    });
    client.subscribe(9, channel_id(&channel));
    let got = publish_until_received(&mut client, |_| {
        server.publish_json("/t", "other.Type", "{}", 2, b"{}");
        server.publish_cdr(
            "/t",
            "std_msgs/msg/Int32",
            "int32 data\n",
            3,
            &[0, 1, 0, 0, 7, 0, 0, 0],
        );
        server.publish_cdr(
            "/t",
            STRING_TYPE,
            STRING_DEFINITION,
            4,
            &cdr_string("same type"),
        );
    });
    assert_eq!(
        (got.log_time, decode_cdr_string(&got.payload).as_str()),
        (4, "same type")
    );
    // Whatever else arrives is of the first type too, and no second channel is advertised.
    for _ in 0..1000 {
        match client.next_frame(Duration::from_millis(300)) {
            None => break,
            Some(Frame::Binary(bytes)) => {
                let m = foxglove_client::decode_message_data(&bytes);
                assert_eq!(m.log_time, 4, "only the matching messages are sent");
            }
            Some(Frame::Json(v)) => {
                if v["op"] == "advertise" {
                    advertised += 1;
                }
            }
            Some(Frame::Closed) => panic!("server closed"),
        }
    }
    assert_eq!(advertised, 1, "one channel for the topic");
}

#[test]
fn the_legacy_subprotocol_alone_is_refused_by_the_sdk() {
    let server = LiveServer::start(loopback(), "legacy").expect("start");
    match Client::connect(server.local_addr(), &["foxglove.websocket.v1"]) {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            assert_eq!(response.status(), 400);
        }
        Err(e) => panic!("expected HTTP 400, got {e}"),
        Ok(_) => panic!("the SDK accepted foxglove.websocket.v1"),
    }
    // Offering both, as the Foxglove app may, works.
    let client = Client::connect(
        server.local_addr(),
        &["foxglove.websocket.v1", "foxglove.sdk.v1"],
    )
    .expect("connect");
    assert_eq!(client.subprotocol.as_deref(), Some("foxglove.sdk.v1"));
}

#[test]
fn stop_closes_connections_and_frees_the_port() {
    let server = LiveServer::start(loopback(), "stop").expect("start");
    let addr = server.local_addr();
    let (mut client, _) = Client::connect_sdk_v1(addr);
    wait_for_clients(&server, 1);
    let started = Instant::now();
    server.stop();
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "stop took {:?}",
        started.elapsed()
    );
    let mut closed = false;
    for _ in 0..100 {
        match client.next_frame(WAIT) {
            Some(Frame::Closed) => {
                closed = true;
                break;
            }
            Some(Frame::Json(_)) => continue,
            other => panic!("expected a close, got {other:?}"),
        }
    }
    assert!(closed, "client saw the close");
    let again = LiveServer::start(addr, "again").expect("the port is free after stop");
    assert_eq!(again.local_addr(), addr);
}

#[test]
fn starting_on_a_taken_port_is_an_error() {
    let server = LiveServer::start(loopback(), "first").expect("start");
    match LiveServer::start(server.local_addr(), "second") {
        Err(LiveError::Start { addr, .. }) => assert_eq!(addr, server.local_addr()),
        Err(e) => panic!("expected a Start error, got {e}"),
        Ok(_) => panic!("two servers bound one port"),
    }
}
