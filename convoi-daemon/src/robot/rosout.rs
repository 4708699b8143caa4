//! convoi's log on `/rosout` (rcl_interfaces/msg/Log), as every ROS 2 node
//! logs there: `ros2 topic echo /rosout`, `rqt_console` and Foxglove's Log
//! panel show its INFO, WARN and ERROR lines next to everyone else's.
//!
//! [`RosoutLayer`] is a `tracing` layer the binary installs for every
//! subcommand; it forwards nothing until [`Rosout::start`] attaches a
//! forwarder (the daemon, once its node is up). Each line becomes a `Log`
//! that goes into a bounded queue with `try_send` — never waiting, so no
//! thread that logs is held up by DDS — and a task publishes the queue with
//! rcl's QoS (reliable, transient local, depth 1000, lifespan 10 s). Lines
//! that find the queue full are counted, not kept. Lines logged while that
//! task publishes (RustDDS's own complaints about the publish) are not
//! forwarded: a full `/rosout` cannot feed itself.

use super::clock::wall_now;
use crate::logging::EventFields;
use arc_swap::ArcSwapOption;
use convoi_ros::msgs::Log;
use convoi_ros::node::{NodeError, RosNode};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::sync::mpsc;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// Lines waiting to be published, at most.
pub const QUEUE: usize = 1024;

/// Where the layer sends lines while a forwarder runs.
struct Sink {
    tx: mpsc::Sender<Log>,
    logger: String,
    dropped: Arc<AtomicU64>,
}

static SINK: ArcSwapOption<Sink> = ArcSwapOption::const_empty();

thread_local! {
    /// Set while this thread publishes on `/rosout`.
    static PUBLISHING: Cell<bool> = const { Cell::new(false) };
}

/// The `tracing` layer that sends INFO and higher to `/rosout` while a
/// forwarder runs (see the module's text).
#[derive(Debug, Default, Clone, Copy)]
pub struct RosoutLayer;

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let level = match *meta.level() {
            Level::ERROR => Log::ERROR,
            Level::WARN => Log::WARN,
            Level::INFO => Log::INFO,
            _ => return,
        };
        if PUBLISHING.with(Cell::get) {
            return;
        }
        let guard = SINK.load();
        let Some(sink) = guard.as_ref() else {
            return;
        };
        let f = EventFields::of(event);
        let log = Log {
            // System time, as rcutils stamps every line (also under use_sim_time).
            stamp: convoi_ros::convert::time(wall_now()),
            level,
            name: sink.logger.clone(),
            msg: f.text(),
            file: f
                .log_file
                .clone()
                .unwrap_or_else(|| meta.file().unwrap_or_default().to_string()),
            function: f
                .log_module_path
                .clone()
                .or_else(|| meta.module_path().map(str::to_owned))
                .unwrap_or_else(|| f.target(event).to_string()),
            line: f.log_line.or(meta.line()).unwrap_or(0),
        };
        if sink.tx.try_send(log).is_err() {
            sink.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The running forwarder: its task publishes the queue on `/rosout`.
#[derive(Debug)]
pub struct Rosout {
    task: tokio::task::JoinHandle<()>,
    dropped: Arc<AtomicU64>,
}

impl Rosout {
    /// Advertises `/rosout` on `node` and forwards the log to it from a task
    /// on `rt` until [`finish`](Self::finish).
    pub fn start(node: &mut RosNode, rt: &tokio::runtime::Handle) -> Result<Self, NodeError> {
        let publisher = node.rosout_publisher()?;
        let (tx, mut rx) = mpsc::channel::<Log>(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let task = rt.spawn(async move {
            while let Some(log) = rx.recv().await {
                PUBLISHING.with(|p| p.set(true));
                let _ = publisher.publish(log);
                PUBLISHING.with(|p| p.set(false));
            }
        });
        SINK.store(Some(Arc::new(Sink {
            tx,
            logger: node.logger_name(),
            dropped: dropped.clone(),
        })));
        Ok(Self { task, dropped })
    }

    /// Lines that found the queue full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Stops forwarding; the lines queued so far are published (for at most
    /// `wait`), then the publisher goes (before the node: see
    /// [`RosNode`]'s closing order).
    pub fn finish(self, rt: &tokio::runtime::Runtime, wait: Duration) {
        SINK.store(None);
        let mut task = self.task;
        let drained = rt.block_on(async { tokio::time::timeout(wait, &mut task).await.is_ok() });
        if !drained {
            task.abort();
            let _ = rt.block_on(task);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn info_and_higher_become_log_records_with_their_fields_and_debug_does_not() {
        let (tx, mut rx) = mpsc::channel::<Log>(4);
        let dropped = Arc::new(AtomicU64::new(0));
        SINK.store(Some(Arc::new(Sink {
            tx,
            logger: "robot1.convoi".into(),
            dropped: dropped.clone(),
        })));
        crate::logging::tests::bridge_log();
        let subscriber = tracing_subscriber::registry().with(RosoutLayer);
        tracing::subscriber::with_default(subscriber, || {
            tracing::debug!("not forwarded");
            tracing::info!(goal = 3, "goal reached (topic, after {:.1} s)", 4.31);
            tracing::warn!(input = "scan", "dropped: wrong frame");
            tracing::error!("recording: no space");
            // A line of the `log` crate, through its bridge.
            log::warn!(target: "rustdds::dds", "a DDS fault");
            PUBLISHING.with(|p| p.set(true));
            tracing::warn!("a complaint of the publish itself");
            PUBLISHING.with(|p| p.set(false));
            // The queue holds 4: the fifth and sixth are counted.
            tracing::info!("fifth");
            tracing::info!("sixth");
        });
        SINK.store(None);
        let mut got = Vec::new();
        while let Ok(log) = rx.try_recv() {
            got.push(log);
        }
        let lines: Vec<(u8, &str)> = got.iter().map(|l| (l.level, l.msg.as_str())).collect();
        assert_eq!(
            lines,
            [
                (Log::INFO, "goal reached (topic, after 4.3 s) goal=3"),
                (Log::WARN, "dropped: wrong frame input=\"scan\""),
                (Log::ERROR, "recording: no space"),
                (Log::WARN, "a DDS fault"),
            ]
        );
        assert_eq!(dropped.load(Ordering::Relaxed), 2);
        let first = &got[0];
        assert_eq!(first.name, "robot1.convoi");
        assert!(first.file.ends_with("rosout.rs"), "{first:?}");
        assert_eq!(first.function, "convoi_daemon::robot::rosout::tests");
        assert!(first.line > 0);
        let bridged = &got[3];
        assert!(bridged.file.ends_with("rosout.rs"), "{bridged:?}");
        assert_eq!(bridged.function, "convoi_daemon::robot::rosout::tests");
        assert!(bridged.line > first.line, "{bridged:?}");
        // Without a forwarder nothing is sent (and nothing fails).
        let subscriber = tracing_subscriber::registry().with(RosoutLayer);
        tracing::subscriber::with_default(subscriber, || tracing::info!("no sink"));
    }
}
