//! `/tf` and `/tf_static` into the transform tree, as tf2_ros's
//! TransformListener reads them: `/tf` reliable, volatile, depth 100;
//! `/tf_static` reliable, transient local (a static broadcaster that
//! started before convoi is still heard). A transform the tree refuses
//! (a loop, a frame its own parent, not finite, too old) is logged once
//! per kind and counted.

use super::inputs::InputCounters;
use convoi_core::config::RosSection;
use convoi_core::tf::{TfBuffer, TfInsertError};
use convoi_ros::msgs::TfMessage;
use convoi_ros::node::{NodeError, Qos, RosNode, Subscription};
use futures::StreamExt;
use std::collections::HashSet;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, PoisonError};
use tokio::runtime::Handle;

/// The transform tree the robot side shares: filled here, read by the goal task.
pub type SharedTf = Arc<Mutex<TfBuffer>>;

/// Subscribes `ros.tf_topic` and `ros.tf_static_topic` into `tf` on `rt`.
pub fn listen(
    node: &mut RosNode,
    ros: &RosSection,
    tf: SharedTf,
    counters: Arc<InputCounters>,
    rt: &Handle,
) -> Result<(), NodeError> {
    let dynamic = node.subscribe::<TfMessage>(&ros.tf_topic, Qos::tf())?;
    let fixed = node.subscribe::<TfMessage>(&ros.tf_static_topic, Qos::Latched)?;
    let task = pump(
        rt,
        dynamic,
        ros.tf_topic.clone(),
        false,
        tf.clone(),
        counters.clone(),
    );
    node.adopt(task);
    let task = pump(rt, fixed, ros.tf_static_topic.clone(), true, tf, counters);
    node.adopt(task);
    Ok(())
}

fn kind(e: &TfInsertError) -> &'static str {
    match e {
        TfInsertError::EmptyFrame { .. } => "empty frame",
        TfInsertError::SelfParent(_) => "own parent",
        TfInsertError::Loop { .. } => "loop",
        TfInsertError::NotFinite { .. } => "not finite",
        TfInsertError::TooOld { .. } => "too old",
        TfInsertError::TooManyFrames { .. } => "too many frames",
    }
}

/// One transform into the tree; on refusal its kind and why.
fn insert(
    tree: &mut TfBuffer,
    t: &convoi_ros::msgs::TransformStamped,
    is_static: bool,
) -> Result<(), (&'static str, String)> {
    let stamp = convoi_ros::convert::stamp(&t.header).map_err(|e| ("stamp", e.to_string()))?;
    let iso =
        convoi_ros::convert::transform_isometry(t).map_err(|e| ("not finite", e.to_string()))?;
    tree.set_transform(&t.header.frame_id, &t.child_frame_id, stamp, iso, is_static)
        .map_err(|e| (kind(&e), e.to_string()))
}

fn pump(
    rt: &Handle,
    sub: Subscription<TfMessage>,
    topic: String,
    is_static: bool,
    tf: SharedTf,
    counters: Arc<InputCounters>,
) -> tokio::task::JoinHandle<()> {
    rt.spawn(async move {
        let mut logged: HashSet<&'static str> = HashSet::new();
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let msg = match item {
                Ok((msg, _)) => msg,
                Err(e) => {
                    counters.dropped.fetch_add(1, Ordering::Relaxed);
                    if logged.insert("decode") {
                        tracing::warn!(topic = %topic, "dropped: tf2_msgs/TFMessage does not decode: {}", convoi_core::quoted::cut(&format!("{e:?}")));
                    }
                    continue;
                }
            };
            let mut tree = tf.lock().unwrap_or_else(PoisonError::into_inner);
            for t in &msg.transforms {
                if let Err((kind, why)) = insert(&mut tree, t, is_static) {
                    counters.dropped.fetch_add(1, Ordering::Relaxed);
                    if logged.insert(kind) {
                        tracing::warn!(topic = %topic, "transform dropped: {why} (logged once per kind, all counted in the status)");
                    }
                }
            }
        }
    })
}
