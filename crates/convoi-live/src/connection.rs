//! The server's tasks: the accept loop, one task per connection (handshake,
//! then a writer and a reader), and the reporter that logs viewers' drops.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures_util::{SinkExt, Stream, StreamExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;
use tokio::task::JoinSet;
use tokio_tungstenite::WebSocketStream;
use tokio_tungstenite::tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tokio_tungstenite::tungstenite::http::{HeaderValue, StatusCode};
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;
use tokio_tungstenite::tungstenite::protocol::{CloseFrame, WebSocketConfig};
use tokio_tungstenite::tungstenite::{self, Message};

use crate::client_publish::{ClientChannels, ClientMessage, ViewerReply};
use crate::protocol::{self, BadRequest, ClientBinary, Level, Request as ClientRequest};
use crate::shared::{Registered, Shared};
use crate::viewer::{Outgoing, Viewer};

/// Connections open at once, viewers and handshakes in progress together;
/// a connection beyond this is closed as soon as it is accepted.
const MAX_CONNECTIONS: usize = 2 * crate::MAX_VIEWERS;
/// A client that has not completed the WebSocket handshake by then is cut.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a close handshake may take before the connection is cut.
const CLOSE_GRACE: Duration = Duration::from_millis(1500);
/// Client messages are small JSON requests and the messages of client
/// channels (a goal pose is 100 bytes); anything bigger is refused.
const MAX_CLIENT_MESSAGE: usize = 1 << 20;
/// How often the reporter looks at the viewers' drops.
const REPORT_TICK: Duration = Duration::from_secs(1);

/// Accepts connections until `shutdown` says so, then gives the open ones
/// `grace` to close before cutting them. The listener (and so the port) is
/// released before this returns.
pub(crate) async fn accept_loop(
    listener: TcpListener,
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
    grace: Duration,
) {
    let mut connections = JoinSet::new();
    loop {
        let accepted = tokio::select! {
            _ = shutdown.wait_for(|stop| *stop) => break,
            accepted = listener.accept() => accepted,
        };
        while connections.try_join_next().is_some() {}
        match accepted {
            Ok((stream, peer)) if connections.len() >= MAX_CONNECTIONS => {
                drop(stream);
                shared.refused(peer, "too many connections open");
            }
            Ok((stream, peer)) => {
                connections.spawn(connection(stream, peer, shared.clone(), shutdown.clone()));
            }
            Err(e) => {
                // Out of file descriptors and the like: wait instead of spinning.
                shared.accept_failed(&e);
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
    drop(listener);
    let closed = tokio::time::timeout(grace, async {
        while connections.join_next().await.is_some() {}
    })
    .await
    .is_ok();
    if !closed {
        tracing::warn!(
            left = connections.len(),
            "live: viewers did not close in time; their connections were cut"
        );
    }
    connections.abort_all();
    while connections.join_next().await.is_some() {}
}

/// Logs, at most once per `interval` per viewer, that a viewer is losing
/// messages. Runs until `shutdown`. (Publishing itself does no I/O.)
pub(crate) async fn reporter(
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
    interval: Duration,
) {
    // Viewer id → (drops when last logged, when).
    let mut logged: HashMap<u64, (u64, Instant)> = HashMap::new();
    loop {
        tokio::select! {
            _ = shutdown.wait_for(|stop| *stop) => return,
            () = tokio::time::sleep(REPORT_TICK) => {}
        }
        let now = Instant::now();
        let viewers = shared.viewer_stats();
        logged.retain(|id, _| viewers.iter().any(|v| v.id == *id));
        for v in viewers {
            let (before, due) = match logged.get(&v.id) {
                Some(&(before, at)) => (before, now.duration_since(at) >= interval),
                None => (0, true),
            };
            if v.dropped_messages > before && due {
                tracing::warn!(
                    viewer = v.id,
                    peer = %v.peer,
                    dropped_messages = v.dropped_messages,
                    dropped_bytes = v.dropped_bytes,
                    since_last = v.dropped_messages - before,
                    queued_bytes = v.queued_bytes,
                    budget = crate::VIEWER_QUEUE_BYTES,
                    "live: viewer reads slower than we publish; its oldest messages are dropped (logged at most every {}s)",
                    interval.as_secs()
                );
                logged.insert(v.id, (v.dropped_messages, now));
            }
        }
    }
}

/// Why a viewer's connection ended.
#[derive(Debug)]
enum Ended {
    /// The viewer closed it or the socket failed.
    Gone(Option<tungstenite::Error>),
    /// Its protocol-message queue overflowed.
    Kicked,
    /// The server stops.
    Stopped,
}

/// One connection: the handshake, then the viewer until it goes.
async fn connection(
    stream: TcpStream,
    peer: SocketAddr,
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
) {
    // Message data goes out as soon as it is written; no Nagle delay.
    let _ = stream.set_nodelay(true);
    let mut chosen = None;
    let negotiate = |request: &Request, mut response: Response| {
        let offered = request
            .headers()
            .get_all("sec-websocket-protocol")
            .iter()
            .filter_map(|v| v.to_str().ok());
        match protocol::select_subprotocol(offered) {
            Some(subprotocol) => {
                response.headers_mut().insert(
                    "sec-websocket-protocol",
                    HeaderValue::from_static(subprotocol),
                );
                chosen = Some(subprotocol);
                Ok(response)
            }
            None => {
                let mut refusal = ErrorResponse::new(Some(format!(
                    "convoi live view: offer the WebSocket subprotocol {} or {}",
                    protocol::SUBPROTOCOL_SDK_V1,
                    protocol::SUBPROTOCOL_WEBSOCKET_V1
                )));
                *refusal.status_mut() = StatusCode::BAD_REQUEST;
                Err(refusal)
            }
        }
    };
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE));
    let handshake =
        tokio_tungstenite::accept_hdr_async_with_config(stream, negotiate, Some(config));
    let ws = tokio::select! {
        _ = shutdown.wait_for(|stop| *stop) => return,
        done = tokio::time::timeout(HANDSHAKE_TIMEOUT, handshake) => match done {
            Ok(Ok(ws)) => ws,
            Ok(Err(e)) => {
                tracing::debug!(%peer, error = %e, "live: handshake failed");
                return;
            }
            Err(_) => {
                tracing::debug!(%peer, "live: no handshake within {HANDSHAKE_TIMEOUT:?}");
                return;
            }
        },
    };
    let Some(subprotocol) = chosen else {
        return;
    };
    match shared.register(peer, subprotocol) {
        Registered::Viewer(viewer) => {
            let ended = serve(ws, &viewer, &shared, shutdown).await;
            shared.unregister(&viewer, &ended_reason(&ended));
        }
        Registered::Full => {
            let reason = format!(
                "convoi live view: {} viewers are connected, the most it serves; try again later",
                crate::MAX_VIEWERS
            );
            shared.refused(peer, "viewer limit reached");
            refuse(ws, &reason).await;
        }
    }
}

fn ended_reason(ended: &Ended) -> String {
    match ended {
        Ended::Gone(None) => "closed by the viewer".into(),
        Ended::Gone(Some(e)) => protocol::cut(&e.to_string()),
        Ended::Kicked => format!(
            "disconnected: more than {} protocol messages waited for it",
            crate::VIEWER_CONTROL_MESSAGES
        ),
        Ended::Stopped => "server stopped".into(),
    }
}

/// Tells a connection over the viewer limit why, and closes it.
async fn refuse(mut ws: WebSocketStream<TcpStream>, reason: &str) {
    let status = protocol::status(Level::Error, reason);
    let close = CloseFrame {
        code: CloseCode::Again,
        reason: reason.into(),
    };
    let _ = tokio::time::timeout(CLOSE_GRACE, async {
        if ws.send(Message::text(status)).await.is_ok() && ws.close(Some(close)).await.is_ok() {
            // Until the client answers the close (or goes).
            while let Some(Ok(_)) = ws.next().await {}
        }
    })
    .await;
}

/// Runs a registered viewer until it goes, is kicked, or the server stops.
async fn serve(
    ws: WebSocketStream<TcpStream>,
    viewer: &Arc<Viewer>,
    shared: &Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
) -> Ended {
    let (mut sink, mut stream) = ws.split();
    let ended = tokio::select! {
        e = write_loop(&mut sink, viewer) => Ended::Gone(Some(e)),
        e = read_loop(&mut stream, viewer, shared) => Ended::Gone(e),
        () = viewer.kicked() => Ended::Kicked,
        _ = shutdown.wait_for(|stop| *stop) => Ended::Stopped,
    };
    let (code, reason) = match &ended {
        Ended::Gone(_) => return ended,
        Ended::Kicked => (CloseCode::Policy, "protocol message queue overflowed"),
        Ended::Stopped => (CloseCode::Away, "server stopped"),
    };
    let close = CloseFrame {
        code,
        reason: reason.into(),
    };
    // A stalled viewer never takes the close: cut after the grace period.
    let _ = tokio::time::timeout(CLOSE_GRACE, async {
        if sink.send(Message::Close(Some(close))).await.is_ok() {
            while let Some(Ok(_)) = stream.next().await {}
        }
    })
    .await;
    ended
}

/// Writes the viewer's queues to the socket; returns only on a write error.
async fn write_loop(
    sink: &mut (impl SinkExt<Message, Error = tungstenite::Error> + Unpin),
    viewer: &Viewer,
) -> tungstenite::Error {
    loop {
        let message = match viewer.next_outgoing().await {
            Outgoing::Text(text) => Message::text(text),
            Outgoing::Data(data) => Message::binary(protocol::message_data(&data)),
        };
        if let Err(e) = sink.send(message).await {
            return e;
        }
    }
}

/// Serves the viewer's requests and client messages; returns when it
/// closes (`None`) or the socket fails.
async fn read_loop(
    stream: &mut (impl Stream<Item = Result<Message, tungstenite::Error>> + Unpin),
    viewer: &Arc<Viewer>,
    shared: &Shared,
) -> Option<tungstenite::Error> {
    let mut client_channels = ClientChannels::default();
    while let Some(message) = stream.next().await {
        match message {
            Ok(Message::Text(text)) => match protocol::parse_request(text.as_str()) {
                Ok(request) => handle(request, viewer, shared, &mut client_channels),
                Err(bad) => bad_request(viewer, &bad),
            },
            Ok(Message::Binary(frame)) => client_binary(&frame, viewer, shared, &client_channels),
            Ok(_) => {}
            Err(e) => return Some(e),
        }
    }
    None
}

/// Says why client publishing is refused on a server that offers none.
fn no_client_publishing(shared: &Shared) -> String {
    let hint = &shared.options.client_publish_hint;
    if hint.is_empty() {
        "client publishing is not enabled on this server".into()
    } else {
        format!("client publishing is not enabled on this server: {hint}")
    }
}

/// A binary frame: a client message on an accepted channel goes to the
/// handler; anything else is answered with a status error.
fn client_binary(frame: &[u8], viewer: &Arc<Viewer>, shared: &Shared, channels: &ClientChannels) {
    let error = |message: &str| {
        tracing::debug!(
            viewer = viewer.id,
            "live: client message refused: {message}"
        );
        viewer.send_control(protocol::status(Level::Error, message));
    };
    let (channel_id, payload) = match protocol::parse_client_binary(frame) {
        ClientBinary::MessageData {
            channel_id,
            payload,
        } => (channel_id, payload),
        ClientBinary::Unsupported(what) => {
            return error(&format!("{what}: not supported by this server"));
        }
    };
    if shared.options.client_topics.is_empty() {
        return error(&no_client_publishing(shared));
    }
    let Some(channel) = channels.get(channel_id) else {
        return error(&format!(
            "client message on channel {channel_id}, which is not advertised (or was refused)"
        ));
    };
    let Some(handler) = shared.client_handler() else {
        return error(&format!(
            "{}: this server does not take client messages yet; send again in a moment",
            channel.topic
        ));
    };
    tracing::debug!(
        viewer = viewer.id,
        topic = %channel.topic,
        bytes = payload.len(),
        "live: client message"
    );
    let message = ClientMessage {
        topic: channel.topic.clone(),
        schema_name: channel.schema_name.clone(),
        payload: payload.to_vec(),
        from: ViewerReply::new(viewer),
    };
    if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (handler.0)(message))).is_err() {
        tracing::error!(viewer = viewer.id, topic = %channel.topic, "live: the client message handler panicked");
        viewer.send_control(protocol::status(
            Level::Error,
            &format!("{}: the server failed to take the message", channel.topic),
        ));
    }
}

fn bad_request(viewer: &Viewer, bad: &BadRequest) {
    tracing::debug!(viewer = viewer.id, "live: bad request: {bad}");
    viewer.send_control(protocol::status(Level::Error, &bad.to_string()));
}

/// Subscribes and unsubscribes, accepts or refuses client channels,
/// answering what cannot be done with a status.
fn handle(
    request: ClientRequest,
    viewer: &Arc<Viewer>,
    shared: &Shared,
    client_channels: &mut ClientChannels,
) {
    match request {
        ClientRequest::Advertise { channels } if shared.options.client_topics.is_empty() => {
            tracing::debug!(
                viewer = viewer.id,
                channels = channels.len(),
                "live: client advertise refused"
            );
            viewer.send_control(protocol::status(
                Level::Error,
                &no_client_publishing(shared),
            ));
        }
        ClientRequest::Advertise { channels } => {
            for c in channels {
                match client_channels.advertise(c, &shared.options.client_topics) {
                    Ok(accepted) => tracing::info!(
                        viewer = viewer.id,
                        peer = %viewer.peer,
                        topic = %accepted.topic,
                        schema = %accepted.schema_name,
                        "live: the viewer may publish"
                    ),
                    Err(why) => {
                        tracing::debug!(viewer = viewer.id, "live: client channel refused: {why}");
                        viewer.send_control(protocol::status(Level::Error, &why));
                    }
                }
            }
        }
        ClientRequest::Unadvertise { channel_ids } => {
            for id in channel_ids {
                if !client_channels.unadvertise(id) {
                    viewer.send_control(protocol::status(
                        Level::Warning,
                        &format!("unadvertise: no client channel {id}"),
                    ));
                }
            }
        }
        ClientRequest::Subscribe { subscriptions } => {
            for s in subscriptions {
                let Some(channel) = shared.channels.by_id(s.channel_id) else {
                    viewer.send_control(protocol::status(
                        Level::Warning,
                        &format!("subscribe: no channel {}", s.channel_id),
                    ));
                    continue;
                };
                if viewer.add_subscription(s.id, channel.id) {
                    channel.subscribe(viewer.clone(), s.id);
                } else {
                    viewer.send_control(protocol::status(
                        Level::Warning,
                        &format!(
                            "subscribe: subscription id {} is in use, or channel {} is already subscribed",
                            s.id, s.channel_id
                        ),
                    ));
                }
            }
        }
        ClientRequest::Unsubscribe { subscription_ids } => {
            for id in subscription_ids {
                match viewer.channel_of(id) {
                    Some(channel_id) => {
                        // The channel stops queueing for it first, then what
                        // it queued goes: nothing more is sent for it.
                        if let Some(channel) = shared.channels.by_id(channel_id) {
                            channel.unsubscribe(viewer.id, id);
                        }
                        viewer.remove_subscription(id);
                    }
                    None => viewer.send_control(protocol::status(
                        Level::Warning,
                        &format!("unsubscribe: no subscription {id}"),
                    )),
                }
            }
        }
    }
}
