//! The `convoi` binary's log: lines on stderr (the journal under systemd)
//! and, while `convoi run` is active, on `/rosout`
//! ([`crate::robot::rosout`]).
//!
//! Without `RUST_LOG` the filter is [`DEFAULT_FILTER`]: convoi at INFO, its
//! DDS stack (RustDDS, ros2-client) at WARN, less the lines of [`NOISE`]:
//! warnings RustDDS gives about normal operation, which a person reading
//! the journal cannot tell from a real fault. `RUST_LOG` replaces both (all
//! of RustDDS: `RUST_LOG=info,rustdds=debug`).

use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// The filter when `RUST_LOG` is not set.
pub const DEFAULT_FILTER: &str = "info,rustdds=warn,ros2_client=warn";

/// Lines of the DDS stack that say nothing is wrong: (target, the start of
/// the message). Each was seen in every normal run:
pub const NOISE: &[(&str, &str)] = &[
    // Every datagram over 1500 bytes (any scan, image or path of more than
    // ~180 points: RustDDS fragments nothing under 64 kB on loopback), some
    // ten a second.
    // (RustDDS's four send paths each say it.)
    (
        "rustdds::network::udp_sender",
        "try_send_to_locator: Message size = ",
    ),
    (
        "rustdds::network::udp_sender",
        "send_to_locator: Message size = ",
    ),
    (
        "rustdds::network::udp_sender",
        "try_send_to_multicast_locator_via: Message size = ",
    ),
    (
        "rustdds::network::udp_sender",
        "send_to_multicast_locator_via: Message size = ",
    ),
    // A built-in reader of another participant announced with loopback
    // locators only, which RustDDS does not send to when it uses other
    // interfaces: ~30 a second (docs/floods.md).
    (
        "rustdds::rtps::writer",
        "send_message_to_readers: No locators for RtpsReaderProxy",
    ),
    // Once at start: convoi needs no ROS installation, so none set it.
    ("ros2_client::distributions", "ROS_DISTRO is not set"),
    // ros2-client's way of saying "no reader matched yet" (it answers 0):
    // `sim serve` asks every step until the goal's first reader matched.
    ("ros2_client::node", "get_subscription_count: Publisher "),
];

/// Whether `target`'s line `message` is in [`NOISE`].
pub fn is_noise(target: &str, message: &str) -> bool {
    NOISE
        .iter()
        .any(|(t, m)| target.starts_with(t) && message.starts_with(m))
}

/// Drops the lines of [`NOISE`] for every layer.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoiseFilter;

impl<S: Subscriber> Layer<S> for NoiseFilter {
    fn event_enabled(&self, event: &Event<'_>, _ctx: Context<'_, S>) -> bool {
        let target = event.metadata().target();
        // RustDDS and ros2-client log through the `log` crate: their lines
        // come as events of target `log` with the real one in `log.target`.
        if target != "log" && !target.starts_with("rustdds") && !target.starts_with("ros2_client") {
            return true;
        }
        let fields = EventFields::of(event);
        !is_noise(fields.target(event), &fields.message)
    }
}

/// An event's message, its other fields as `key=value` text, and what the
/// `log` crate's bridge puts in `log.*` fields (the line's real target,
/// module, file and line).
#[derive(Debug, Default)]
pub struct EventFields {
    /// The `message` field.
    pub message: String,
    /// The other fields, `key=value` separated by spaces (not `log.*`).
    pub fields: String,
    /// `log.target`.
    pub log_target: Option<String>,
    /// `log.module_path`.
    pub log_module_path: Option<String>,
    /// `log.file`.
    pub log_file: Option<String>,
    /// `log.line`.
    pub log_line: Option<u32>,
}

impl EventFields {
    /// The fields of `event`.
    pub fn of(event: &Event<'_>) -> Self {
        let mut f = Self::default();
        event.record(&mut f);
        f
    }

    /// The line's target: `log.target` for a line of the `log` crate.
    pub fn target<'a>(&'a self, event: &'a Event<'_>) -> &'a str {
        self.log_target
            .as_deref()
            .unwrap_or_else(|| event.metadata().target())
    }

    /// The message, then the other fields, as the journal's lines have them.
    pub fn text(&self) -> String {
        let mut out = self.message.clone();
        if !self.fields.is_empty() {
            if !out.is_empty() {
                out.push(' ');
            }
            out.push_str(&self.fields);
        }
        out
    }

    fn other(&mut self, field: &Field, value: std::fmt::Arguments<'_>) {
        use std::fmt::Write as _;
        if !self.fields.is_empty() {
            self.fields.push(' ');
        }
        let _ = write!(self.fields, "{}={value}", field.name());
    }
}

impl Visit for EventFields {
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "message" => self.message.push_str(value),
            "log.target" => self.log_target = Some(value.to_owned()),
            "log.module_path" => self.log_module_path = Some(value.to_owned()),
            "log.file" => self.log_file = Some(value.to_owned()),
            _ => self.other(field, format_args!("{value:?}")),
        }
    }

    fn record_u64(&mut self, field: &Field, value: u64) {
        match field.name() {
            "log.line" => self.log_line = u32::try_from(value).ok(),
            _ => self.other(field, format_args!("{value}")),
        }
    }

    fn record_i64(&mut self, field: &Field, value: i64) {
        self.other(field, format_args!("{value}"));
    }

    fn record_bool(&mut self, field: &Field, value: bool) {
        self.other(field, format_args!("{value}"));
    }

    fn record_f64(&mut self, field: &Field, value: f64) {
        self.other(field, format_args!("{value}"));
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        use std::fmt::Write as _;
        match field.name() {
            "message" => {
                let _ = write!(self.message, "{value:?}");
            }
            name if name.starts_with("log.") => {}
            _ => self.other(field, format_args!("{value:?}")),
        }
    }
}

/// Installs the log for the whole process: `RUST_LOG` or
/// [`DEFAULT_FILTER`] with [`NoiseFilter`], stderr (coloured only for a
/// person at a terminal, never in a journal or a file, nor with
/// `NO_COLOR`), and [`crate::robot::rosout::RosoutLayer`].
pub fn init() {
    let from_env = tracing_subscriber::EnvFilter::try_from_default_env().ok();
    let noise = from_env.is_none().then_some(NoiseFilter);
    let filter = from_env.unwrap_or_else(|| tracing_subscriber::EnvFilter::new(DEFAULT_FILTER));
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(
            std::io::IsTerminal::is_terminal(&std::io::stderr())
                && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()),
        );
    tracing_subscriber::registry()
        .with(filter)
        .with(noise)
        .with(stderr)
        .with(crate::robot::rosout::RosoutLayer)
        .init();
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// Collects the messages of the events that reach it.
    #[derive(Clone, Default)]
    struct Seen(Arc<Mutex<Vec<String>>>);

    impl<S: Subscriber> Layer<S> for Seen {
        fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
            self.0.lock().unwrap().push(EventFields::of(event).text());
        }
    }

    /// The `log` crate's lines as `tracing` events, as `init` has them.
    pub(crate) fn bridge_log() {
        let _ = tracing_log::LogTracer::init();
    }

    #[test]
    fn the_noise_goes_and_real_faults_of_the_same_targets_stay() {
        bridge_log();
        let seen = Seen::default();
        let subscriber = tracing_subscriber::registry()
            .with(NoiseFilter)
            .with(seen.clone());
        tracing::subscriber::with_default(subscriber, || {
            tracing::warn!(target: "rustdds::network::udp_sender", "try_send_to_locator: Message size = {}", 1630);
            tracing::warn!(target: "rustdds::network::udp_sender", "send_to_locator: send_to 127.0.0.1:7411 : Network unreachable");
            tracing::warn!(target: "rustdds::rtps::writer", "send_message_to_readers: No locators for RtpsReaderProxy {{ remote_reader_guid: .. }}");
            tracing::warn!(target: "rustdds::dds::with_key::datawriter", "Write timed out (reliable send window full): topic=\"rt/convoi/status\"");
            tracing::warn!("try_send_to_locator: Message size = 1 (not RustDDS's)");
            // As the `log` bridge gives RustDDS's and ros2-client's lines.
            log::warn!(target: "rustdds::network::udp_sender", "try_send_to_locator: Message size = {}", 2524);
            log::warn!(target: "rustdds::network::udp_sender", "send_to_locator: Message size = {}", 5912);
            log::warn!(target: "ros2_client::distributions", "ROS_DISTRO is not set; ros2-client was built for 'jazzy'.");
            log::error!(target: "ros2_client::node", "get_subscription_count: Publisher GUID {{..}} not known to node.");
            log::error!(target: "ros2_client::node", "Cannot notify spin task to stop: Closed(..)");
        });
        assert_eq!(
            *seen.0.lock().unwrap(),
            [
                "send_to_locator: send_to 127.0.0.1:7411 : Network unreachable",
                "Write timed out (reliable send window full): topic=\"rt/convoi/status\"",
                "try_send_to_locator: Message size = 1 (not RustDDS's)",
                // A real fault: not noise (the node closes so that it is not
                // logged, convoi_ros::node).
                "Cannot notify spin task to stop: Closed(..)",
            ]
        );
    }

    #[test]
    fn the_default_filter_parses_and_keeps_the_dds_stack_at_warn() {
        let f = tracing_subscriber::EnvFilter::new(DEFAULT_FILTER);
        let text = f.to_string();
        for d in ["rustdds=warn", "ros2_client=warn", "info"] {
            assert!(text.contains(d), "{text}");
        }
    }
}
