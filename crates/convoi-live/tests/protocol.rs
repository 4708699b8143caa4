//! convoi-live against a real Foxglove WebSocket client on 127.0.0.1:
//! handshake, `serverInfo`, `advertise`, `subscribe`, binary `Message Data`,
//! and a viewer that stops reading.

mod foxglove_client;
mod std_string;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use convoi_live::{
    ClientTopic, LiveError, LiveOptions, LiveServer, MAX_VIEWERS, SUBPROTOCOL_SDK_V1,
    SUBPROTOCOL_WEBSOCKET_V1, VIEWER_QUEUE_BYTES,
};
use foxglove_client::{Client, Frame, MessageData, channel_id};
use std_string::{STRING_DEFINITION, STRING_TYPE, cdr_string};

const WAIT: Duration = Duration::from_secs(10);

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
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
fn the_legacy_subprotocol_is_accepted_and_unknown_ones_refused() {
    let server = LiveServer::start(loopback(), "legacy").expect("start");
    server.publish_cdr(
        "/chatter",
        STRING_TYPE,
        STRING_DEFINITION,
        1,
        &cdr_string("legacy"),
    );
    // What Lichtblick and @foxglove/ws-protocol's FoxgloveClient offer.
    let mut legacy =
        Client::connect(server.local_addr(), &[SUBPROTOCOL_WEBSOCKET_V1]).expect("connect");
    assert_eq!(
        legacy.subprotocol.as_deref(),
        Some(SUBPROTOCOL_WEBSOCKET_V1)
    );
    let info = legacy.expect_op("serverInfo", WAIT);
    assert_eq!(info["name"], "legacy");
    let channel = legacy.expect_channel("/chatter", WAIT, |_| {});
    assert_eq!(channel["schema"], STRING_DEFINITION, "schemas inline");
    legacy.subscribe(0, channel_id(&channel));
    let got = publish_until_received(&mut legacy, |_| {
        server.publish_cdr(
            "/chatter",
            STRING_TYPE,
            STRING_DEFINITION,
            2,
            &cdr_string("legacy"),
        );
    });
    assert_eq!((got.subscription_id, got.log_time), (0, 2));
    assert_eq!(decode_cdr_string(&got.payload), "legacy");

    // Offering both, as the Foxglove app may: the SDK's is chosen.
    let client = Client::connect(
        server.local_addr(),
        &[SUBPROTOCOL_WEBSOCKET_V1, SUBPROTOCOL_SDK_V1],
    )
    .expect("connect");
    assert_eq!(client.subprotocol.as_deref(), Some(SUBPROTOCOL_SDK_V1));

    // Anything else is refused at the handshake.
    for offered in [&["foxglove.sdk.v1.1"][..], &["chat"], &[]] {
        match Client::connect(server.local_addr(), offered) {
            Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
                assert_eq!(response.status(), 400, "{offered:?}");
            }
            Err(e) => panic!("{offered:?}: expected HTTP 400, got {e}"),
            Ok(_) => panic!("{offered:?} was accepted"),
        }
    }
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

/// A 1 MiB message `n` of [`BLOB_TYPE`] (same layout as [`blob`]).
fn big_blob(n: u64, bytes: usize) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    out.extend_from_slice(&u32::try_from(bytes).expect("fits").to_le_bytes());
    let mut data = vec![n as u8; bytes];
    data[..8].copy_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&data);
    out
}

/// Connects, subscribes to `topic` as `subscription_id`, proves the
/// subscription with one message and drains what the proof queued.
fn subscribed(server: &LiveServer, topic: &str, subscription_id: u32, payload: &[u8]) -> Client {
    let (mut client, _) = Client::connect_sdk_v1(server.local_addr());
    let channel = client.expect_channel(topic, WAIT, |_| {});
    client.subscribe(subscription_id, channel_id(&channel));
    publish_until_received(&mut client, |_| {
        server.publish_cdr(topic, BLOB_TYPE, BLOB_DEFINITION, BASE, payload);
    });
    for _ in 0..1000 {
        if client
            .next_message_data(Duration::from_millis(200))
            .is_none()
        {
            break;
        }
    }
    client
}

/// What a stalled viewer's counters add up to: every message handed to its
/// queue was sent, is queued, or was dropped.
fn handled(v: &convoi_live::ViewerStats) -> u64 {
    v.sent_messages + v.queued_messages as u64 + v.dropped_messages
}

#[test]
fn two_stalled_viewers_hold_at_most_their_byte_budget_and_count_their_drops() {
    const MIB: usize = 1 << 20;
    // Four budgets' worth of 1 MiB messages.
    let flood = (4 * VIEWER_QUEUE_BYTES / MIB) as u64;
    let server = LiveServer::start(loopback(), "convoi camera").expect("start");
    let first = big_blob(0, MIB);
    server.publish_cdr("/camera", BLOB_TYPE, BLOB_DEFINITION, BASE, &first);
    // Two viewers that subscribe and never read again, and one that reads.
    let stalled = [
        subscribed(&server, "/camera", 1, &first),
        subscribed(&server, "/camera", 2, &first),
    ];
    let mut reader = subscribed(&server, "/camera", 3, &first);
    wait_for_clients(&server, 3);
    let before = server.viewers();
    assert_eq!(before.len(), 3);

    // The reader reports every log time it receives, from its own thread.
    let (seen_tx, seen_rx) = mpsc::channel();
    let reading = std::thread::spawn(move || {
        while let Some(m) = reader.next_message_data(Duration::from_secs(20)) {
            let last = m.log_time == BASE + flood;
            if seen_tx.send((m.log_time, m.payload.len())).is_err() || last {
                break;
            }
        }
        reader
    });
    // Lockstep with the reader (bounded waits), so it never falls behind.
    for n in 1..=flood {
        server.publish_cdr(
            "/camera",
            BLOB_TYPE,
            BLOB_DEFINITION,
            BASE + n,
            &big_blob(n, MIB),
        );
        let (log_time, len) = seen_rx.recv_timeout(WAIT).unwrap_or_else(|_| {
            panic!("the reading viewer did not get message {n} within {WAIT:?}")
        });
        assert_eq!((log_time, len), (BASE + n, 8 + MIB), "in order, none lost");
    }
    let _reader = reading.join().expect("reader thread");

    let after = server.viewers();
    for (i, v) in after.iter().enumerate().take(2) {
        eprintln!("stalled viewer {}: {v:?}", i + 1);
        assert!(
            v.peak_queued_bytes <= VIEWER_QUEUE_BYTES,
            "viewer {} held {} bytes, budget {VIEWER_QUEUE_BYTES}",
            v.id,
            v.peak_queued_bytes
        );
        assert!(v.queued_bytes <= VIEWER_QUEUE_BYTES);
        // What neither its queue nor its socket's buffers took was dropped.
        assert!(
            v.dropped_messages > 0,
            "a stalled viewer lost messages: {v:?}"
        );
        assert!(v.dropped_bytes >= v.dropped_messages * MIB as u64);
        assert_eq!(
            handled(v) - handled(&before[i]),
            flood,
            "every message is sent, queued or dropped"
        );
    }
    let reader_stats = &after[2];
    assert_eq!(reader_stats.dropped_messages, 0, "{reader_stats:?}");
    assert_eq!(reader_stats.queued_messages, 0, "{reader_stats:?}");
    drop(stalled);
}

#[test]
fn a_message_larger_than_the_budget_is_dropped_for_the_viewer_and_counted() {
    let server = LiveServer::start(loopback(), "convoi huge").expect("start");
    let small = big_blob(1, 100);
    server.publish_cdr("/camera", BLOB_TYPE, BLOB_DEFINITION, BASE, &small);
    let mut client = subscribed(&server, "/camera", 1, &small);
    let before = server.viewers()[0].clone();
    // Its frame (payload + 13 bytes of header) is just over the budget.
    let huge = big_blob(2, VIEWER_QUEUE_BYTES + 1 - 13 - 8);
    assert_eq!(huge.len() + 13, VIEWER_QUEUE_BYTES + 1);
    server.publish_cdr("/camera", BLOB_TYPE, BLOB_DEFINITION, BASE + 2, &huge);
    server.publish_cdr("/camera", BLOB_TYPE, BLOB_DEFINITION, BASE + 3, &small);
    let got = client.next_message_data(WAIT).expect("the next message");
    assert_eq!(
        got.log_time,
        BASE + 3,
        "the huge one was dropped, the next one sent"
    );
    let after = server.viewers()[0].clone();
    assert_eq!(after.dropped_messages - before.dropped_messages, 1);
    assert_eq!(
        after.dropped_bytes - before.dropped_bytes,
        VIEWER_QUEUE_BYTES as u64 + 1
    );
    assert_eq!(server.clients(), 1, "the viewer stays");
}

#[test]
fn the_viewer_after_the_last_allowed_is_refused_until_one_leaves() {
    let server = LiveServer::start(loopback(), "convoi cap").expect("start");
    let mut viewers: Vec<Client> = (0..MAX_VIEWERS)
        .map(|_| Client::connect_sdk_v1(server.local_addr()).0)
        .collect();
    wait_for_clients(&server, MAX_VIEWERS);
    assert_eq!(server.refused_connections(), 0);

    // One too many: told why, then closed.
    let mut extra = Client::connect(server.local_addr(), &[SUBPROTOCOL_SDK_V1]).expect("handshake");
    let status = extra.expect_op("status", WAIT);
    assert_eq!(status["level"], 2, "{status}");
    let message = status["message"].as_str().unwrap_or_default();
    assert!(
        message.contains(&format!("{MAX_VIEWERS} viewers")),
        "{status}"
    );
    let mut closed = false;
    for _ in 0..100 {
        match extra.next_frame(WAIT) {
            Some(Frame::Closed) => {
                closed = true;
                break;
            }
            Some(Frame::Json(v)) => assert_ne!(v["op"], "serverInfo", "not served: {v}"),
            other => panic!("expected a close, got {other:?}"),
        }
    }
    assert!(closed, "the extra connection was closed");
    assert_eq!(server.refused_connections(), 1);
    assert_eq!(server.clients(), MAX_VIEWERS);

    // One leaves: the slot frees.
    drop(viewers.pop());
    wait_for_clients(&server, MAX_VIEWERS - 1);
    let (again, info) = Client::connect_sdk_v1(server.local_addr());
    assert_eq!(info["name"], "convoi cap");
    wait_for_clients(&server, MAX_VIEWERS);
    assert_eq!(server.refused_connections(), 1);
    drop((again, viewers));
}

/// Floods `/blob` with 1 MiB messages until the stalled viewer's socket and
/// queue are full (drops counted), so nothing more it is sent gets out.
fn stall(server: &LiveServer, viewer_index: usize) {
    let deadline = Instant::now() + WAIT;
    for n in 0..10_000u64 {
        server.publish_cdr(
            "/blob",
            BLOB_TYPE,
            BLOB_DEFINITION,
            BASE + n,
            &big_blob(n, 1 << 20),
        );
        if server.viewers()[viewer_index].dropped_messages > 0 {
            return;
        }
        assert!(Instant::now() < deadline, "no drops within {WAIT:?}");
    }
    panic!("no drops after 10,000 MiB");
}

#[test]
fn a_viewer_whose_protocol_messages_pile_up_is_disconnected() {
    let server = LiveServer::start(loopback(), "convoi kick").expect("start");
    let first = big_blob(0, 100);
    server.publish_cdr("/blob", BLOB_TYPE, BLOB_DEFINITION, BASE, &first);
    let mut client = subscribed(&server, "/blob", 1, &first);
    stall(&server, 0);
    // Each bad request is answered with a status, which queues behind the
    // full socket; the queue's bound is reached and the viewer cut.
    for _ in 0..=convoi_live::VIEWER_CONTROL_MESSAGES {
        client.send_text(r#"{"op":"getParameters","parameterNames":[]}"#);
    }
    wait_for_clients(&server, 0);
    assert!(server.viewers().is_empty());
}

#[test]
fn stop_cuts_a_stalled_viewer_and_frees_the_port() {
    let server = LiveServer::start(loopback(), "convoi stop").expect("start");
    let addr = server.local_addr();
    let first = big_blob(0, 100);
    server.publish_cdr("/blob", BLOB_TYPE, BLOB_DEFINITION, BASE, &first);
    let stalled = subscribed(&server, "/blob", 1, &first);
    stall(&server, 0);
    let (done_tx, done_rx) = mpsc::channel();
    std::thread::spawn(move || {
        server.stop();
        let _ = done_tx.send(());
    });
    done_rx
        .recv_timeout(Duration::from_secs(20))
        .expect("stop returns although the viewer never takes its close frame");
    let again = LiveServer::start(addr, "again").expect("the port is free after stop");
    assert_eq!(again.local_addr(), addr);
    drop(stalled);
}

#[test]
fn bad_requests_are_answered_with_a_status_and_unsubscribe_stops_the_data() {
    let server = LiveServer::start(loopback(), "convoi requests").expect("start");
    server.publish_cdr("/t", STRING_TYPE, STRING_DEFINITION, 1, &cdr_string("x"));
    let (mut client, _) = Client::connect_sdk_v1(server.local_addr());
    let channel = client.expect_channel("/t", WAIT, |_| {});
    let id = channel_id(&channel);
    let status_for = |client: &mut Client, request: &str| {
        client.send_text(request);
        let status = client.expect_op("status", WAIT);
        status["message"].as_str().unwrap_or_default().to_owned()
    };
    assert!(status_for(&mut client, "not json").contains("not a JSON object"));
    assert_eq!(
        status_for(&mut client, r#"{"op":"advertise","channels":[]}"#),
        "client publishing is not enabled on this server"
    );
    assert!(
        status_for(&mut client, r#"{"op":"getParameters","parameterNames":[]}"#)
            .contains("\"getParameters\" is not supported")
    );
    client.send_binary(&[0x01, 1, 0, 0, 0, 9]);
    assert_eq!(
        client.expect_op("status", WAIT)["message"],
        "client publishing is not enabled on this server"
    );
    client.send_binary(&[0x02, 1, 0, 0, 0]);
    assert!(
        client.expect_op("status", WAIT)["message"]
            .as_str()
            .unwrap_or_default()
            .contains("service calls (opcode 0x02): not supported")
    );
    assert!(
        status_for(
            &mut client,
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":999}]}"#
        )
        .contains("no channel 999")
    );
    assert!(
        status_for(&mut client, r#"{"op":"unsubscribe","subscriptionIds":[5]}"#)
            .contains("no subscription 5")
    );
    client.subscribe(1, id);
    publish_until_received(&mut client, |_| {
        server.publish_cdr("/t", STRING_TYPE, STRING_DEFINITION, 2, &cdr_string("x"));
    });
    // The same channel twice, or the id again: refused.
    client.subscribe(2, id);
    let status = client.expect_op("status", WAIT);
    assert!(
        status["message"]
            .as_str()
            .unwrap_or_default()
            .contains("already subscribed"),
        "{status}"
    );

    client.send_text(r#"{"op":"unsubscribe","subscriptionIds":[1]}"#);
    // Once the server counts no subscription, nothing more arrives.
    let deadline = Instant::now() + WAIT;
    while server.viewers()[0].subscriptions != 0 {
        assert!(Instant::now() < deadline, "unsubscribe not applied");
        std::thread::sleep(Duration::from_millis(10));
    }
    for _ in 0..1000 {
        if client
            .next_message_data(Duration::from_millis(300))
            .is_none()
        {
            break;
        }
    }
    for n in 0..5 {
        server.publish_cdr(
            "/t",
            STRING_TYPE,
            STRING_DEFINITION,
            10 + n,
            &cdr_string("x"),
        );
    }
    assert_eq!(client.next_message_data(Duration::from_millis(500)), None);
    assert_eq!(
        server.clients(),
        1,
        "bad requests do not cost the connection"
    );
}

#[test]
fn a_latched_channel_sends_its_latest_message_once_to_each_new_subscriber() {
    let server = LiveServer::start(loopback(), "convoi latched").expect("start");
    server.publish_cdr_latched("/goal", STRING_TYPE, STRING_DEFINITION, 1, &cdr_string("a"));
    server.publish_cdr_latched("/goal", STRING_TYPE, STRING_DEFINITION, 2, &cdr_string("b"));
    server.publish_cdr(
        "/plain",
        STRING_TYPE,
        STRING_DEFINITION,
        3,
        &cdr_string("p"),
    );
    let (mut early, _) = Client::connect_sdk_v1(server.local_addr());
    let mut channels = Vec::new();
    early.expect_channel("/goal", WAIT, |c| channels.push(c.clone()));
    let id = |topic: &str| {
        channel_id(
            channels
                .iter()
                .find(|c| c["topic"] == topic)
                .unwrap_or_else(|| panic!("{topic} in {channels:?}")),
        )
    };
    early.subscribe(1, id("/goal"));
    early.subscribe(2, id("/plain"));
    // The latest goal at once, with its own log time; nothing of /plain.
    let m = early.next_message_data(WAIT).expect("the latched goal");
    assert_eq!((m.subscription_id, m.log_time), (1, 2));
    assert_eq!(decode_cdr_string(&m.payload), "b");
    assert_eq!(early.next_message_data(Duration::from_millis(300)), None);
    // A newer goal reaches the subscriber once, and becomes the latest.
    server.publish_cdr_latched("/goal", STRING_TYPE, STRING_DEFINITION, 4, &cdr_string("c"));
    let m = early.next_message_data(WAIT).expect("the new goal");
    assert_eq!((m.subscription_id, m.log_time), (1, 4));
    assert_eq!(early.next_message_data(Duration::from_millis(300)), None);
    // A later viewer gets only the latest.
    let (mut late, _) = Client::connect_sdk_v1(server.local_addr());
    let goal = late.expect_channel("/goal", WAIT, |_| {});
    late.subscribe(7, channel_id(&goal));
    let m = late.next_message_data(WAIT).expect("the latched goal");
    assert_eq!((m.subscription_id, m.log_time), (7, 4));
    assert_eq!(decode_cdr_string(&m.payload), "c");
    assert_eq!(late.next_message_data(Duration::from_millis(300)), None);
    // Unsubscribed and subscribed again: the latest again.
    late.send_text(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#);
    late.subscribe(8, channel_id(&goal));
    let m = late
        .next_message_data(WAIT)
        .expect("the latched goal again");
    assert_eq!((m.subscription_id, m.log_time), (8, 4));
}

/// A client advertise of `topic` as channel `id` (cdr, `schema`).
fn client_advertise(client: &mut Client, id: u32, topic: &str, schema: &str) {
    client.send_text(
        &serde_json::json!({
            "op": "advertise",
            "channels": [{ "id": id, "topic": topic, "encoding": "cdr", "schemaName": schema }],
        })
        .to_string(),
    );
}

/// A `Client Message Data` frame on channel `id`.
fn client_message(id: u32, payload: &[u8]) -> Vec<u8> {
    let mut frame = vec![0x01];
    frame.extend_from_slice(&id.to_le_bytes());
    frame.extend_from_slice(payload);
    frame
}

#[test]
fn client_messages_reach_the_handler_only_on_offered_topics_once_it_is_set() {
    let server = LiveServer::start_with(
        loopback(),
        LiveOptions {
            client_topics: vec![ClientTopic {
                topic: "/goal_pose".into(),
                schema_names: vec!["geometry_msgs/msg/PoseStamped".into()],
            }],
            ..LiveOptions::named("convoi client publish")
        },
    )
    .expect("start");
    let (mut client, info) = Client::connect_sdk_v1(server.local_addr());
    assert_eq!(info["capabilities"], serde_json::json!(["clientPublish"]));
    assert_eq!(info["supportedEncodings"], serde_json::json!(["cdr"]));
    client_advertise(
        &mut client,
        1,
        "/goal_pose",
        "geometry_msgs/msg/PoseStamped",
    );
    // No handler yet: refused, saying so.
    client.send_binary(&client_message(1, b"early"));
    let status = client.expect_op("status", WAIT);
    assert_eq!(status["level"], 2, "{status}");
    assert!(
        status["message"]
            .as_str()
            .unwrap_or_default()
            .contains("/goal_pose: this server does not take client messages yet"),
        "{status}"
    );
    let (tx, rx) = mpsc::channel();
    server.on_client_message(move |m| {
        if m.payload == b"panic" {
            panic!("the handler fails");
        }
        m.from.info(&format!("took {} bytes", m.payload.len()));
        let _ = tx.send((m.topic, m.schema_name, m.payload, m.from.viewer));
    });
    client.send_binary(&client_message(1, b"pose"));
    let status = client.expect_op("status", WAIT);
    assert_eq!(
        (status["level"].as_u64(), status["message"].as_str()),
        (Some(0), Some("took 4 bytes"))
    );
    let (topic, schema, payload, viewer) = rx.recv_timeout(WAIT).expect("handed over");
    assert_eq!(
        (topic.as_str(), schema.as_str(), payload.as_slice()),
        ("/goal_pose", "geometry_msgs/msg/PoseStamped", &b"pose"[..])
    );
    assert_eq!(viewer, server.viewers()[0].id);
    // A panic in the handler is caught: the viewer is told, and stays.
    client.send_binary(&client_message(1, b"panic"));
    let status = client.expect_op("status", WAIT);
    assert!(
        status["message"]
            .as_str()
            .unwrap_or_default()
            .contains("failed to take the message"),
        "{status}"
    );
    // Another topic, or this one with another schema: refused, and nothing
    // sent on them reaches the handler.
    client_advertise(&mut client, 2, "/cmd_vel", "geometry_msgs/msg/Twist");
    assert!(
        client.expect_op("status", WAIT)["message"]
            .as_str()
            .unwrap_or_default()
            .contains("clients may publish only on /goal_pose")
    );
    client_advertise(&mut client, 3, "/goal_pose", "geometry_msgs/msg/Pose");
    assert!(
        client.expect_op("status", WAIT)["message"]
            .as_str()
            .unwrap_or_default()
            .contains("schema \"geometry_msgs/msg/Pose\" is not accepted")
    );
    for id in [2, 3] {
        client.send_binary(&client_message(id, b"x"));
        assert!(
            client.expect_op("status", WAIT)["message"]
                .as_str()
                .unwrap_or_default()
                .contains(&format!("channel {id}, which is not advertised"))
        );
    }
    // Unadvertised, the channel takes no more.
    client.send_text(r#"{"op":"unadvertise","channelIds":[1]}"#);
    client.send_binary(&client_message(1, b"late"));
    assert!(
        client.expect_op("status", WAIT)["message"]
            .as_str()
            .unwrap_or_default()
            .contains("channel 1, which is not advertised")
    );
    assert!(
        rx.try_recv().is_err(),
        "only the one message was handed over"
    );
    assert_eq!(server.clients(), 1);
}
