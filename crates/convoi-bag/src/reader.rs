//! Reading MCAP files: convoi's own and other people's (`ros2 bag record -s
//! mcap`, the Python `rosbags` and `mcap-ros2-support` writers). A file cut
//! short (its writer killed) is read up to its last complete chunk.

use crate::error::BagError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Largest bag read into memory, bytes (16 GiB).
pub const MAX_BAG_BYTES: u64 = 16 << 30;

/// One message as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Its topic.
    pub topic: String,
    /// The schema name (`sensor_msgs/msg/LaserScan`), empty without one.
    pub schema: String,
    /// The message encoding (`cdr`, `json`, …).
    pub encoding: String,
    /// When it was logged, ns.
    pub log_time: u64,
    /// When it was published, ns.
    pub publish_time: u64,
    /// The bytes.
    pub data: Vec<u8>,
}

/// A metadata record: its name and entries.
pub type Metadata = (String, BTreeMap<String, String>);

/// Per-topic figures.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct TopicInfo {
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages.
    pub count: u64,
    /// First log time, ns.
    pub first: u64,
    /// Last log time, ns.
    pub last: u64,
    /// Payload bytes.
    pub bytes: u64,
}

/// A bag's contents.
#[derive(Debug, Clone, PartialEq)]
pub struct Bag {
    /// The file.
    pub path: PathBuf,
    /// Every message in log-time order.
    pub messages: Vec<BagMessage>,
    /// The MCAP header's profile.
    pub profile: String,
    /// The MCAP header's library.
    pub library: String,
    /// Whether the file ended early (no footer): read up to its last complete chunk.
    pub truncated: bool,
    /// Why reading stopped early, if it did.
    pub stopped: Option<String>,
    /// The metadata records, by name, in file order.
    pub metadata: Vec<Metadata>,
}

impl Bag {
    /// Reads `path` whole (a directory is a rosbag2 bag: its single `.mcap` file).
    pub fn read(path: &Path) -> Result<Self, BagError> {
        let file = resolve(path)?;
        let io = |e: std::io::Error| BagError::Io {
            path: file.clone(),
            message: e.to_string(),
        };
        let len = std::fs::metadata(&file).map_err(io)?.len();
        if len > MAX_BAG_BYTES {
            return Err(BagError::Io {
                path: file,
                message: format!("{len} bytes: larger than the {MAX_BAG_BYTES}-byte limit"),
            });
        }
        let buf = std::fs::read(&file).map_err(io)?;
        if !buf.starts_with(mcap::MAGIC) {
            return Err(BagError::Mcap {
                path: file,
                message: "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
            });
        }
        let (profile, library, metadata) = header_and_metadata(&buf);
        let complete = buf.len() >= 8 && buf.ends_with(mcap::MAGIC);
        let options = if complete {
            enumset::EnumSet::empty()
        } else {
            enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic)
        };
        let stream = mcap::MessageStream::new_with_options(&buf, options)
            .map_err(|e| BagError::mcap(&file, e))?;
        let mut messages = Vec::new();
        let mut stopped = None;
        for m in stream {
            match m {
                Ok(m) => messages.push(BagMessage {
                    topic: m.channel.topic.clone(),
                    schema: m
                        .channel
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    encoding: m.channel.message_encoding.clone(),
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    data: m.data.into_owned(),
                }),
                Err(e) => {
                    stopped = Some(e.to_string());
                    break;
                }
            }
        }
        if stopped.is_some() && complete {
            return Err(BagError::Mcap {
                path: file,
                message: stopped.unwrap_or_default(),
            });
        }
        messages.sort_by_key(|m| m.log_time);
        Ok(Self {
            path: file,
            messages,
            profile,
            library,
            truncated: !complete,
            stopped,
            metadata,
        })
    }

    /// Per-topic counts, times and sizes.
    pub fn topics(&self) -> BTreeMap<String, TopicInfo> {
        let mut out: BTreeMap<String, TopicInfo> = BTreeMap::new();
        for m in &self.messages {
            let t = out.entry(m.topic.clone()).or_insert_with(|| TopicInfo {
                schema: m.schema.clone(),
                encoding: m.encoding.clone(),
                first: m.log_time,
                ..TopicInfo::default()
            });
            t.count += 1;
            t.first = t.first.min(m.log_time);
            t.last = t.last.max(m.log_time);
            t.bytes += m.data.len() as u64;
        }
        out
    }

    /// The messages of `topic`.
    pub fn on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a BagMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }
}

/// The `.mcap` file of `path` (itself, or the only one in a rosbag2 directory).
fn resolve(path: &Path) -> Result<PathBuf, BagError> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    let io = |e: std::io::Error| BagError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.len() {
        1 => Ok(files.remove(0)),
        0 => Err(BagError::Io {
            path: path.to_path_buf(),
            message: "a directory without an .mcap file (is it a rosbag2 bag in the sqlite3 format? convoi reads MCAP: `ros2 bag record -s mcap`)".into(),
        }),
        n => Err(BagError::Io {
            path: path.to_path_buf(),
            message: format!("{n} .mcap files (a split bag): give one file"),
        }),
    }
}

/// The header record's profile and library, and the metadata records (they
/// lie between the chunks).
fn header_and_metadata(buf: &[u8]) -> (String, String, Vec<Metadata>) {
    let Ok(reader) = mcap::read::LinearReader::new_with_options(
        buf,
        enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic),
    ) else {
        return Default::default();
    };
    let (mut profile, mut library) = (String::new(), String::new());
    let mut metadata = Vec::new();
    // A cut file ends in a record cut short: what comes before it counts.
    for record in reader.map_while(Result::ok) {
        match record {
            mcap::records::Record::Header(h) => (profile, library) = (h.profile, h.library),
            mcap::records::Record::Metadata(m) => metadata.push((m.name, m.metadata)),
            _ => {}
        }
    }
    (profile, library, metadata)
}

impl Bag {
    /// The entries of the first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }
}
