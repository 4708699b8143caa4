//! The DDS node: a ROS 2 participant on `ros2-client` / RustDDS with typed
//! publishers and subscriptions, the QoS profiles ROS uses, the domain from
//! `ROS_DOMAIN_ID` (which ros2-client does not read) and the network
//! interfaces pinned when asked. It knows topics and types, not the
//! pipeline: the daemon wires the streams into its slots.
//!
//! It also closes in the order ros2-client and RustDDS expect, so that a
//! normal exit logs none of their errors: the tasks that hold its endpoints
//! first ([`RosNode::adopt`]), then the ROS node (which tells its spinner to
//! stop), then the spinner (its own readers), and the DDS participant last.
//! An endpoint dropped after the participant logs `Cannot remove
//! Reader/Writer … Disconnected`; a node dropped after its spinner logs
//! `Cannot notify spin task to stop: Closed`.

use crate::action::{self, ActionServer, ActionServerOptions};
use crate::msgs::{self, RosAction, RosMessage};
use ros2_client::dds::rustdds::policy::ResourceLimits;
use ros2_client::dds::rustdds::{
    DomainParticipant, DomainParticipantBuilder, GUID, QosPolicies, QosPolicyBuilder, RTPSEntity,
    TopicKind,
};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{ActionTypeName, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use std::net::{IpAddr, SocketAddr};
use std::time::{Duration, Instant};
use thiserror::Error;
use tokio::task::JoinHandle;

pub use convoi_msgs::qos::Qos;
pub use ros2_client::MessageInfo;
pub use ros2_client::dds::{Publisher, Spinner, Subscription};

/// Why the node or one of its endpoints could not be made.
#[derive(Debug, Error)]
pub enum NodeError {
    /// `ROS_DOMAIN_ID` is set but not a domain number.
    #[error("ROS_DOMAIN_ID = {0:?} is not a DDS domain (0 to 232)")]
    DomainEnv(String),
    /// The DDS participant could not be created.
    #[error("DDS participant on domain {domain}: {message}")]
    Participant {
        /// The domain.
        domain: u16,
        /// RustDDS's message.
        message: String,
    },
    /// The node could not be created.
    #[error("ROS node {name:?}: {message}")]
    Node {
        /// The node name.
        name: String,
        /// ros2-client's message.
        message: String,
    },
    /// An action server could not be made.
    #[error("action {action:?}: {message}")]
    Action {
        /// The action name.
        action: String,
        /// Why.
        message: String,
    },
    /// A topic name ROS does not accept.
    #[error("topic {topic:?}: {message}")]
    Topic {
        /// The name.
        topic: String,
        /// Why.
        message: String,
    },
}

/// A [`Qos`] as RustDDS and ros2-client take it (a trait because `Qos` is
/// plain data of convoi-msgs, which knows no DDS).
pub trait DdsQos {
    /// The DDS QoS of the topic: the profile, and resource limits of
    /// [`Qos::depth`] samples. Without them RustDDS keeps up to 64 samples of
    /// every topic whatever its history depth: 1.3 GB of 20 MB camera frames.
    fn topic_policies(self) -> QosPolicies;
    /// The ros2-client profile.
    fn profile(self) -> QosProfile;
}

impl DdsQos for Qos {
    fn topic_policies(self) -> QosPolicies {
        let depth = i32::try_from(self.depth()).unwrap_or(i32::MAX);
        QosPolicies::from(&self.profile()).modify_by(
            &QosPolicyBuilder::new()
                .resource_limits(ResourceLimits {
                    max_samples: depth,
                    max_instances: 1,
                    max_samples_per_instance: depth,
                })
                .build(),
        )
    }

    fn profile(self) -> QosProfile {
        match self {
            Qos::SensorData => QosProfile::subscription_default()
                .reliability(Reliability::BestEffort)
                .history(History::KeepLast {
                    depth: self.depth(),
                }),
            Qos::Reliable {
                depth,
                max_blocking,
            } => QosProfile::subscription_default()
                .reliability(Reliability::Reliable {
                    when_full: WhenFull::Wait(max_blocking),
                })
                .history(History::KeepLast { depth }),
            Qos::Latched => QosProfile::subscription_default()
                .reliability(Reliability::Reliable {
                    when_full: WhenFull::Wait(Duration::from_millis(10)),
                })
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 }),
        }
    }
}

/// Where the node lives on the network.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// The DDS domain.
    pub domain_id: u16,
    /// The node's namespace (`/` or `/robot1`).
    pub namespace: String,
    /// The node's name.
    pub name: String,
    /// Addresses of the interfaces DDS may use (empty: all).
    pub interfaces: Vec<IpAddr>,
}

/// The absolute name of topic `name` for a node in `namespace`: as given
/// when it starts with `/`, else inside the namespace (`scan` → `/scan`, or
/// `/robot1/scan`); what [`RosNode::resolve`] says, before any node exists.
pub fn resolve_name(namespace: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{}/{name}", namespace.trim_end_matches('/'))
    }
}

/// The domain a node should join: `ROS_DOMAIN_ID` when it is set (as every
/// ROS 2 node does), else `configured`.
pub fn domain_from_env(configured: u16) -> Result<(u16, &'static str), NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if v.trim().is_empty() => Ok((configured, "ros.domain_id")),
        Ok(v) => match v.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok((d, "ROS_DOMAIN_ID")),
            _ => Err(NodeError::DomainEnv(v)),
        },
        Err(_) => Ok((configured, "ros.domain_id")),
    }
}

/// How long closing the node waits for each of its tasks and for its
/// spinner to end.
pub const CLOSE_WAIT: Duration = Duration::from_secs(2);

/// rcl's `/rosout` QoS (`rcl_qos_profile_rosout_default`, rcl's
/// `logging_rosout.h`): reliable, transient local, keep last 1000, a
/// lifespan of 10 s: a late `rqt_console` gets the last 10 s of lines.
pub fn rosout_profile() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast {
            depth: ROSOUT_DEPTH,
        })
        .lifespan(Some(Duration::from_secs(10)))
}

/// The history depth of `/rosout` (rcl's).
pub const ROSOUT_DEPTH: usize = 1000;

/// A ROS 2 node on DDS. Its fields are dropped in the order ros2-client and
/// RustDDS need (see the module's text): its adopted tasks first (in
/// `Drop`), then `node`, then `spinner`, then `context`.
pub struct RosNode {
    node: ros2_client::dds::Node,
    spinner: SpinnerEnd,
    context: ros2_client::dds::Context,
    tasks: Vec<JoinHandle<()>>,
    node_name: NodeName,
    domain_id: u16,
    namespace: String,
}

/// The end of the spinner task [`RosNode::spin_on`] started: dropped after
/// the ROS node (whose drop tells the spinner to stop), it waits up to
/// [`CLOSE_WAIT`] for the spinner to end, so that its readers go before the
/// participant does.
#[derive(Default)]
struct SpinnerEnd(Option<std::sync::mpsc::Receiver<()>>);

impl Drop for SpinnerEnd {
    fn drop(&mut self) {
        if let Some(done) = self.0.take() {
            let _ = done.recv_timeout(CLOSE_WAIT);
        }
    }
}

impl Drop for RosNode {
    fn drop(&mut self) {
        // The tasks that hold this node's endpoints end while the node and
        // its participant are there to remove them.
        for task in &self.tasks {
            task.abort();
        }
        let deadline = Instant::now() + CLOSE_WAIT;
        while !self.tasks.iter().all(JoinHandle::is_finished) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNode")
            .field("domain_id", &self.domain_id)
            .finish_non_exhaustive()
    }
}

impl RosNode {
    /// Joins the domain and creates the node.
    pub fn new(config: &NodeConfig) -> Result<Self, NodeError> {
        let mut builder = DomainParticipantBuilder::new(config.domain_id);
        if !config.interfaces.is_empty() {
            builder = builder.with_only_networks(config.interfaces.iter().copied());
        }
        let participant = builder.build().map_err(|e| NodeError::Participant {
            domain: config.domain_id,
            message: e.to_string(),
        })?;
        let context =
            ros2_client::dds::Context::from_domain_participant(participant).map_err(|e| {
                NodeError::Participant {
                    domain: config.domain_id,
                    message: format!("{e:?}"),
                }
            })?;
        let node_error = |message: String| NodeError::Node {
            name: config.name.clone(),
            message,
        };
        let name = NodeName::new(&config.namespace, &config.name)
            .map_err(|e| node_error(e.to_string()))?;
        let node = context
            // ros2-client's own /rosout writer keeps one line and takes
            // nothing from `tracing`: convoi's is [`Self::rosout_publisher`].
            .new_node(name.clone(), NodeOptions::new().enable_rosout(false))
            .map_err(|e| node_error(format!("{e:?}")))?;
        Ok(Self {
            node,
            spinner: SpinnerEnd::default(),
            context,
            tasks: Vec::new(),
            node_name: name,
            domain_id: config.domain_id,
            namespace: config.namespace.clone(),
        })
    }

    /// The absolute name of topic `name`: as given when it starts with `/`,
    /// else inside the node's namespace (`scan` → `/scan`, or `/robot1/scan`).
    /// Resolved here because ros2-client turns a relative name in the root
    /// namespace into `rt//scan`, which no other ROS 2 node subscribes.
    pub fn resolve(&self, name: &str) -> String {
        resolve_name(&self.namespace, name)
    }

    /// The domain joined.
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    /// The node's background task (discovery and graph); run it on the async
    /// runtime for as long as the node lives. [`spin_on`](Self::spin_on)
    /// does, and ends it in order when the node is dropped.
    pub fn spinner(&mut self) -> Result<Spinner, NodeError> {
        self.node.spinner().map_err(|e| NodeError::Node {
            name: "spinner".into(),
            message: format!("{e:?}"),
        })
    }

    /// Runs the node's spinner on `rt` until the node is dropped (which
    /// waits for it to end, up to [`CLOSE_WAIT`]). The runtime must outlive
    /// the node.
    pub fn spin_on(&mut self, rt: &tokio::runtime::Handle) -> Result<(), NodeError> {
        let spinner = self.spinner()?;
        let (done, end) = std::sync::mpsc::sync_channel(1);
        rt.spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::error!("DDS spinner: {e:?}");
            }
            let _ = done.send(());
        });
        self.spinner = SpinnerEnd(Some(end));
        Ok(())
    }

    /// Takes on `task`, a task on the node's runtime that holds endpoints of
    /// this node (a subscription's stream, a publisher): when the node is
    /// dropped the task is aborted, and waited for up to [`CLOSE_WAIT`],
    /// before the node and its participant close.
    pub fn adopt(&mut self, task: JoinHandle<()>) {
        self.tasks.retain(|t| !t.is_finished());
        self.tasks.push(task);
    }

    /// The name of the node's logger, as rcl names it on `/rosout`: the
    /// namespace and the name joined with dots, without the leading slash
    /// (`convoi`, `robot1.convoi`).
    pub fn logger_name(&self) -> String {
        let ns = self.namespace.trim_matches('/').replace('/', ".");
        let name = self.node_name.base_name();
        if ns.is_empty() {
            name.to_string()
        } else {
            format!("{ns}.{name}")
        }
    }

    /// The node's `/rosout` publisher, with rcl's QoS ([`rosout_profile`]).
    /// (ros2-client's own rosout writer keeps one line and is off.)
    pub fn rosout_publisher(&mut self) -> Result<Publisher<msgs::Log>, NodeError> {
        let name = "/rosout";
        let topic_error = |message: String| NodeError::Topic {
            topic: name.to_string(),
            message,
        };
        let profile = rosout_profile();
        let depth = i32::try_from(ROSOUT_DEPTH).unwrap_or(i32::MAX);
        let policies = QosPolicies::from(&profile).modify_by(
            &QosPolicyBuilder::new()
                .resource_limits(ResourceLimits {
                    max_samples: depth,
                    max_instances: 1,
                    max_samples_per_instance: depth,
                })
                .build(),
        );
        let topic = self
            .context
            .domain_participant()
            .create_topic(
                self.dds_topic_name(name)?,
                MessageTypeName::new(msgs::Log::PACKAGE, msgs::Log::NAME).dds_msg_type(),
                &policies,
                TopicKind::NoKey,
            )
            .map_err(|e| topic_error(format!("{e:?}")))?;
        self.node
            .create_publisher(&topic, Some(profile))
            .map_err(|e| topic_error(format!("{e:?}")))
    }

    /// The DDS topic of ROS topic `name` (`scan` → `rt/scan`), as
    /// [`subscribe`](Self::subscribe) and [`publisher`](Self::publisher) name it.
    pub fn dds_topic_name(&self, name: &str) -> Result<String, NodeError> {
        let parsed = Name::parse(&self.resolve(name)).map_err(|e| NodeError::Topic {
            topic: name.to_string(),
            message: e.to_string(),
        })?;
        Ok(parsed.to_dds_name("rt", &self.node_name, ""))
    }

    /// What DDS discovery has found of other participants' endpoints (a
    /// handle that outlives this borrow; for a task that watches it).
    pub fn discovery(&self) -> Discovery {
        let participant = self.context.domain_participant();
        Discovery {
            own: participant.guid(),
            participant,
        }
    }

    fn topic<M: RosMessage>(
        &mut self,
        name: &str,
        qos: Qos,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        let topic_error = |message: String| NodeError::Topic {
            topic: name.to_string(),
            message,
        };
        let dds_name = self.dds_topic_name(name)?;
        // As ros2-client's `Node::create_topic` names and types it, but with
        // the resource limits its QoS profiles cannot carry.
        self.context
            .domain_participant()
            .create_topic(
                dds_name,
                MessageTypeName::new(M::PACKAGE, M::NAME).dds_msg_type(),
                &qos.topic_policies(),
                TopicKind::NoKey,
            )
            .map_err(|e| topic_error(format!("{e:?}")))
    }

    /// Subscribes `name` (relative to the node's namespace unless it starts
    /// with `/`) with `qos`.
    pub fn subscribe<M: RosMessage>(
        &mut self,
        name: &str,
        qos: Qos,
    ) -> Result<Subscription<M>, NodeError> {
        let topic = self.topic::<M>(name, qos)?;
        self.node
            .create_subscription(&topic, Some(qos.profile()))
            .map_err(|e| NodeError::Topic {
                topic: name.to_string(),
                message: format!("{e:?}"),
            })
    }

    /// How many readers `publisher` (advertised by this node) has matched:
    /// every reader, volatile or not, that gets what it publishes from now on.
    pub fn subscription_count<M: RosMessage>(&self, publisher: &Publisher<M>) -> usize {
        publisher.get_subscription_count(&self.node)
    }

    /// Advertises `name` with `qos`.
    pub fn publisher<M: RosMessage>(
        &mut self,
        name: &str,
        qos: Qos,
    ) -> Result<Publisher<M>, NodeError> {
        let topic = self.topic::<M>(name, qos)?;
        self.node
            .create_publisher(&topic, Some(qos.profile()))
            .map_err(|e| NodeError::Topic {
                topic: name.to_string(),
                message: format!("{e:?}"),
            })
    }
}

impl RosNode {
    /// An action server for action `A` named `name` (relative to the node's
    /// namespace unless it starts with `/`, like topics), with
    /// [`ActionServerOptions::default`]; `decide` accepts or rejects each new
    /// goal. Run its request loop with [`ActionServer::spawn`].
    pub fn action_server<A: RosAction>(
        &mut self,
        name: &str,
        decide: impl Fn(&A::Goal) -> Result<(), String> + Send + Sync + 'static,
    ) -> Result<ActionServer<A>, NodeError> {
        self.action_server_with(name, ActionServerOptions::default(), decide)
    }

    /// [`action_server`](Self::action_server) with `options`.
    pub fn action_server_with<A: RosAction>(
        &mut self,
        name: &str,
        options: ActionServerOptions,
        decide: impl Fn(&A::Goal) -> Result<(), String> + Send + Sync + 'static,
    ) -> Result<ActionServer<A>, NodeError> {
        let resolved = self.resolve(name);
        let action_error = |message: String| NodeError::Action {
            action: resolved.clone(),
            message,
        };
        let parsed = Name::parse(&resolved).map_err(|e| action_error(e.to_string()))?;
        let endpoints = self
            .node
            .create_action_server(
                options.service_mapping,
                &parsed,
                &ActionTypeName::new(A::PACKAGE, A::NAME),
                action::default_qos(),
            )
            .map_err(|e| action_error(format!("{e:?}")))?;
        Ok(ActionServer::new(
            resolved.clone(),
            endpoints,
            options,
            Box::new(decide),
        ))
    }
}

/// A writer of another participant, as discovery announced it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemoteWriter {
    /// Its participant's GUID prefix (24 hex digits): one per process.
    pub participant: String,
    /// Where it receives (its first unicast locator), if it said.
    pub address: Option<SocketAddr>,
}

impl std::fmt::Display for RemoteWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.address {
            Some(a) => write!(f, "participant {} at {a}", self.participant),
            None => write!(f, "participant {}", self.participant),
        }
    }
}

/// DDS discovery (SEDP) of the node's participant: the other participants'
/// writers on a topic. A writer is known from its announcement until its
/// participant says goodbye, deletes it, or misses its lease.
#[derive(Clone)]
pub struct Discovery {
    participant: DomainParticipant,
    /// The node's own participant (its GUID prefix is every own endpoint's).
    own: GUID,
}

impl std::fmt::Debug for Discovery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Discovery").finish_non_exhaustive()
    }
}

impl Discovery {
    /// The writers of other participants on each of `dds_topics` (DDS names,
    /// [`RosNode::dds_topic_name`]), in that order: one snapshot of discovery.
    pub fn writers_on(&self, dds_topics: &[String]) -> Vec<Vec<RemoteWriter>> {
        let mut out = vec![Vec::new(); dds_topics.len()];
        for w in self.participant.discovered_writers() {
            let guid = w.writer_proxy.remote_writer_guid;
            if guid.prefix == self.own.prefix {
                continue;
            }
            let topic = &w.publication_topic_data.topic_name;
            for (i, _) in dds_topics.iter().enumerate().filter(|(_, t)| *t == topic) {
                out[i].push(RemoteWriter {
                    participant: format!("{:?}", guid.prefix),
                    address: w
                        .writer_proxy
                        .unicast_locator_list
                        .first()
                        .map(|l| SocketAddr::from(*l)),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_keeps_no_more_samples_than_its_depth() {
        let cases = [
            (Qos::SensorData, 5),
            (
                Qos::Reliable {
                    depth: 10,
                    max_blocking: Duration::from_millis(5),
                },
                10,
            ),
            (
                Qos::Reliable {
                    depth: 0,
                    max_blocking: Duration::from_millis(5),
                },
                1,
            ),
            (Qos::Latched, 1),
            (Qos::tf(), 100),
            (Qos::clock(), 1),
        ];
        for (qos, depth) in cases {
            let policies = qos.topic_policies();
            let limits = policies.resource_limits();
            assert_eq!(
                limits.map(|l| (l.max_samples, l.max_samples_per_instance)),
                Some((depth, depth)),
                "{qos:?}"
            );
            // The rest of the profile is unchanged.
            assert_eq!(
                policies.reliability(),
                QosPolicies::from(&qos.profile()).reliability()
            );
            assert_eq!(
                policies.history(),
                QosPolicies::from(&qos.profile()).history()
            );
        }
        // /tf as tf2_ros offers it: reliable, volatile, keep last 100.
        let tf = QosPolicies::from(&Qos::tf().profile());
        assert!(matches!(
            tf.reliability(),
            Some(ros2_client::dds::rustdds::policy::Reliability::Reliable { .. })
        ));
        assert_eq!(
            tf.durability(),
            Some(ros2_client::dds::rustdds::policy::Durability::Volatile)
        );
        assert_eq!(
            tf.history(),
            Some(ros2_client::dds::rustdds::policy::History::KeepLast { depth: 100 })
        );
    }
}
