//! How a server presents itself beyond its channels: its name, the
//! `serverInfo` metadata, and the topics clients may publish on.

use std::collections::BTreeMap;

/// What [`LiveServer::start_with`](crate::LiveServer::start_with) starts.
#[derive(Debug, Clone, Default)]
pub struct LiveOptions {
    /// Shown in Foxglove (`serverInfo.name`).
    pub name: String,
    /// `serverInfo.metadata`. `ROS_DISTRO` (as foxglove_bridge sends it)
    /// makes Foxglove and Lichtblick treat the data as ROS 2, which their 3D
    /// panel's "Publish pose" needs to write ROS 2 CDR.
    pub metadata: BTreeMap<String, String>,
    /// The topics a client may publish on. Empty (the default): the server
    /// announces no `clientPublish` capability and refuses every client
    /// `advertise` and `Client Message Data` with a `status` error. Not
    /// empty: `clientPublish` with `supportedEncodings: ["cdr"]`; a client
    /// channel is accepted only for one of these topics, encoding `cdr` and
    /// one of the topic's schema names, and its messages go to the handler
    /// set with [`LiveServer::on_client_message`](crate::LiveServer::on_client_message).
    pub client_topics: Vec<ClientTopic>,
    /// Added to the `status` error that refuses client publishing when
    /// `client_topics` is empty, to say how to turn it on (e.g. "set [live]
    /// accept_goals = true"). Empty: nothing added.
    pub client_publish_hint: String,
}

impl LiveOptions {
    /// A server called `name` with no metadata and no client publishing.
    pub fn named(name: &str) -> Self {
        LiveOptions {
            name: name.to_owned(),
            ..LiveOptions::default()
        }
    }
}

/// A topic clients may publish on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClientTopic {
    /// The topic, exactly as the client's `advertise` names it.
    pub topic: String,
    /// The schema names accepted, e.g. `geometry_msgs/msg/PoseStamped` and
    /// `geometry_msgs/PoseStamped` (the name Foxglove's and Lichtblick's 3D
    /// panel advertises).
    pub schema_names: Vec<String>,
}

impl ClientTopic {
    /// What a client may send on this topic, for a refusal.
    pub(crate) fn describe(&self) -> String {
        format!(
            "{} ({}, {})",
            self.topic,
            self.schema_names.join(" or "),
            crate::protocol::CLIENT_ENCODING
        )
    }
}
