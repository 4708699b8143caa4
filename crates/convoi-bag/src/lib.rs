//! # convoi-bag
//!
//! MCAP for convoi: ROS 2 messages as `cdr` with `ros2msg` schemas (the
//! `ros2` profile, as rosbag2's MCAP plugin writes it: [`schema`], [`qos`]),
//! decisions as JSON; a [`writer`] that closes a chunk at least once a
//! flush interval, and a [`reader`] for convoi's files and other people's
//! that reads a cut file up to its last complete chunk.
#![forbid(unsafe_code)]

pub mod error;
pub mod qos;
pub mod reader;
pub mod recorder;
pub mod recording;
pub mod schema;
pub mod series;
mod sink;
mod source;
mod survey;
pub mod writer;

pub use error::BagError;
pub use reader::{Bag, BagMessage, BagSummary, MessageRef, TopicInfo};
pub use recorder::{Recorder, RecorderHandle, RecorderOptions, RecorderStats, Tap, Target};
pub use recording::{RecordingState, RecordingStatus};
pub use series::{Series, SeriesOptions};
pub use sink::DiskFull;
pub use writer::{BagOptions, BagWriter};
