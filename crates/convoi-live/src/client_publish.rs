//! Client publishing (`clientPublish`): the channels a client advertised
//! and the server accepted, and what the server's user gets for each of
//! their messages ([`ClientMessage`], with a way to answer the viewer).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Weak};

use crate::options::ClientTopic;
use crate::protocol::{self, ClientChannelRequest, Level};
use crate::viewer::Viewer;

/// Client channels one connection may have at once; an `advertise` beyond
/// them is refused.
pub(crate) const MAX_CLIENT_CHANNELS: usize = 32;

/// What handles client messages (set with
/// [`LiveServer::on_client_message`](crate::LiveServer::on_client_message)).
#[derive(Clone)]
pub(crate) struct ClientHandler(pub Arc<dyn Fn(ClientMessage) + Send + Sync>);

impl std::fmt::Debug for ClientHandler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ClientHandler")
    }
}

/// One message a viewer published on an accepted client channel.
#[derive(Debug)]
pub struct ClientMessage {
    /// Its topic (one of [`LiveOptions::client_topics`](crate::LiveOptions::client_topics)).
    pub topic: String,
    /// The schema name the client advertised (one the topic accepts).
    pub schema_name: String,
    /// The message as the client encoded it (`cdr`: with its 4-byte
    /// encapsulation header). Not checked: decode it as you would a message
    /// from the network.
    pub payload: Vec<u8>,
    /// The viewer that sent it, to answer.
    pub from: ViewerReply,
}

/// A way to send `status` messages to the viewer a client message came from.
/// Holds no connection open: once the viewer left, sending does nothing.
#[derive(Debug, Clone)]
pub struct ViewerReply {
    /// The server's number for the viewer (as in [`ViewerStats::id`](crate::ViewerStats::id)).
    pub viewer: u64,
    /// Where it connects from.
    pub peer: SocketAddr,
    to: Weak<Viewer>,
}

impl ViewerReply {
    pub(crate) fn new(viewer: &Arc<Viewer>) -> Self {
        ViewerReply {
            viewer: viewer.id,
            peer: viewer.peer,
            to: Arc::downgrade(viewer),
        }
    }

    /// Sends the viewer a `status` of level info (0).
    pub fn info(&self, message: &str) {
        self.send(Level::Info, message);
    }

    /// Sends the viewer a `status` of level error (2).
    pub fn error(&self, message: &str) {
        self.send(Level::Error, message);
    }

    fn send(&self, level: Level, message: &str) {
        if let Some(viewer) = self.to.upgrade() {
            viewer.send_control(protocol::status(level, &protocol::cut(message)));
        }
    }
}

/// A client channel the server accepted.
#[derive(Debug, Clone)]
pub(crate) struct ClientChannel {
    pub topic: String,
    pub schema_name: String,
}

/// The client channels of one connection, by the client's ids.
#[derive(Debug, Default)]
pub(crate) struct ClientChannels {
    by_id: HashMap<u32, ClientChannel>,
}

impl ClientChannels {
    /// Accepts `request` if `offered` has its topic with its schema name and
    /// it is `cdr`; else says why not.
    pub fn advertise(
        &mut self,
        request: ClientChannelRequest,
        offered: &[ClientTopic],
    ) -> Result<&ClientChannel, String> {
        let id = request.id;
        let name = format!("client channel {id} ({})", protocol::cut(&request.topic));
        if self.by_id.contains_key(&id) {
            return Err(format!("{name}: the id is already advertised"));
        }
        if self.by_id.len() >= MAX_CLIENT_CHANNELS {
            return Err(format!(
                "{name}: {MAX_CLIENT_CHANNELS} client channels are advertised, the most a connection may have"
            ));
        }
        let accepted = || {
            offered
                .iter()
                .map(ClientTopic::describe)
                .collect::<Vec<_>>()
                .join(", ")
        };
        let Some(topic) = offered.iter().find(|t| t.topic == request.topic) else {
            return Err(format!(
                "{name}: clients may publish only on {}",
                accepted()
            ));
        };
        if request.encoding != protocol::CLIENT_ENCODING {
            return Err(format!(
                "{name}: encoding {:?} is not supported; clients may publish only on {}",
                protocol::cut(&request.encoding),
                accepted()
            ));
        }
        if !topic.schema_names.contains(&request.schema_name) {
            return Err(format!(
                "{name}: schema {:?} is not accepted; clients may publish only on {}",
                protocol::cut(&request.schema_name),
                accepted()
            ));
        }
        Ok(self.by_id.entry(id).or_insert(ClientChannel {
            topic: request.topic,
            schema_name: request.schema_name,
        }))
    }

    /// Forgets channel `id`; `false` if it was not advertised (or was refused).
    pub fn unadvertise(&mut self, id: u32) -> bool {
        self.by_id.remove(&id).is_some()
    }

    /// The accepted channel `id`.
    pub fn get(&self, id: u32) -> Option<&ClientChannel> {
        self.by_id.get(&id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal_topic() -> Vec<ClientTopic> {
        vec![ClientTopic {
            topic: "/goal_pose".into(),
            schema_names: vec![
                "geometry_msgs/msg/PoseStamped".into(),
                "geometry_msgs/PoseStamped".into(),
            ],
        }]
    }

    fn request(id: u32, topic: &str, encoding: &str, schema: &str) -> ClientChannelRequest {
        ClientChannelRequest {
            id,
            topic: topic.into(),
            encoding: encoding.into(),
            schema_name: schema.into(),
        }
    }

    #[test]
    fn only_the_offered_topic_schema_and_encoding_are_accepted() {
        let offered = goal_topic();
        let mut c = ClientChannels::default();
        assert!(
            c.advertise(
                request(1, "/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
                &offered
            )
            .is_ok()
        );
        assert_eq!(c.get(1).map(|c| c.topic.as_str()), Some("/goal_pose"));
        let again = c.advertise(
            request(1, "/goal_pose", "cdr", "geometry_msgs/msg/PoseStamped"),
            &offered,
        );
        assert!(again.is_err_and(|e| e.contains("already advertised")));
        let other = c.advertise(
            request(2, "/cmd_vel", "cdr", "geometry_msgs/msg/Twist"),
            &offered,
        );
        assert!(other.is_err_and(|e| e.contains(
            "only on /goal_pose (geometry_msgs/msg/PoseStamped or geometry_msgs/PoseStamped, cdr)"
        )),);
        let json = c.advertise(
            request(3, "/goal_pose", "json", "geometry_msgs/msg/PoseStamped"),
            &offered,
        );
        assert!(json.is_err_and(|e| e.contains("encoding \"json\"")));
        let schema = c.advertise(
            request(4, "/goal_pose", "cdr", "geometry_msgs/msg/Pose"),
            &offered,
        );
        assert!(schema.is_err_and(|e| e.contains("schema \"geometry_msgs/msg/Pose\"")));
        assert!(c.get(2).is_none() && c.get(3).is_none() && c.get(4).is_none());
        assert!(c.unadvertise(1));
        assert!(!c.unadvertise(1));
        assert!(c.get(1).is_none());
    }

    #[test]
    fn a_connection_has_at_most_its_share_of_client_channels() {
        let offered = goal_topic();
        let mut c = ClientChannels::default();
        for id in 0..MAX_CLIENT_CHANNELS as u32 {
            assert!(
                c.advertise(
                    request(id, "/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
                    &offered
                )
                .is_ok()
            );
        }
        let over = c.advertise(
            request(999, "/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
            &offered,
        );
        assert!(over.is_err_and(|e| e.contains("the most a connection may have")));
    }
}
