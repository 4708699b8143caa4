//! Reading MCAP files: convoi's own and other people's (`ros2 bag record -s
//! mcap`, the Python `rosbags` and `mcap-ros2-support` writers). A file cut
//! short (its writer killed) is read up to its last complete chunk.
//!
//! The file is read as a stream, never whole: [`Bag::scan`] (`convoi bag
//! info`) holds one record at a time, at most [`MAX_RECORD_BYTES`] however
//! large the file or its chunks claim to be; [`Bag::read`] (`convoi
//! replay`) holds the messages, at most [`MAX_HELD_BYTES`] of them. A
//! message over [`MAX_MESSAGE_BYTES`] and a chunk whose uncompressed size
//! is over [`MAX_CHUNK_BYTES`] are refused by name.

use crate::error::BagError;
use crate::source::Source;
use crate::survey::{Survey, field};
use mcap::McapError;
use mcap::read::ChannelAccumulator;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Largest message, bytes (256 MiB): room for the largest raw image
/// `convoi_msgs::convert` accepts (8192 × 8192 `rgba8`). A longer one is an
/// error that names it.
pub const MAX_MESSAGE_BYTES: usize = 256 << 20;

/// Largest record of any kind, bytes: a message of [`MAX_MESSAGE_BYTES`]
/// and its record header, with room to spare (1 MiB). What the reader holds
/// at most while reading one record.
pub const MAX_RECORD_BYTES: usize = MAX_MESSAGE_BYTES + (1 << 20);

/// Largest chunk, uncompressed (its `uncompressed_size`), bytes (512 MiB):
/// a writer closes a chunk at its chunk size (rosbag2 and convoi: 768 KiB
/// to a few MiB) or after one larger message. A chunk claiming more is
/// refused before anything in it is decompressed.
pub const MAX_CHUNK_BYTES: u64 = 512 << 20;

/// Most message bytes [`Bag::read`] holds (4 GiB): the messages of a bag
/// replayed (`convoi replay` sorts them by log time). [`Bag::scan`] holds
/// none of them and reads a bag of any size.
pub const MAX_HELD_BYTES: u64 = 4 << 30;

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

/// One message as [`Bag::scan`] passes it: borrowed, gone after the call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageRef<'a> {
    /// Its topic.
    pub topic: &'a str,
    /// The schema name, empty without one.
    pub schema: &'a str,
    /// The message encoding.
    pub encoding: &'a str,
    /// When it was logged, ns.
    pub log_time: u64,
    /// When it was published, ns.
    pub publish_time: u64,
    /// The bytes.
    pub data: &'a [u8],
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

impl TopicInfo {
    /// Counts `m` into the figures of its topic in `topics`.
    fn count(topics: &mut BTreeMap<String, TopicInfo>, m: MessageRef<'_>) {
        if !topics.contains_key(m.topic) {
            topics.insert(
                m.topic.to_string(),
                TopicInfo {
                    schema: m.schema.to_string(),
                    encoding: m.encoding.to_string(),
                    first: m.log_time,
                    ..TopicInfo::default()
                },
            );
        }
        if let Some(t) = topics.get_mut(m.topic) {
            t.count += 1;
            t.first = t.first.min(m.log_time);
            t.last = t.last.max(m.log_time);
            t.bytes += m.data.len() as u64;
        }
    }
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

/// What [`Bag::scan`] found: a [`Bag`] without its messages, with their
/// figures.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages.
    pub messages: u64,
    /// Per-topic figures.
    pub topics: BTreeMap<String, TopicInfo>,
    /// The MCAP header's profile.
    pub profile: String,
    /// The MCAP header's library.
    pub library: String,
    /// Whether the file ended early (no footer).
    pub truncated: bool,
    /// Why reading stopped early, if it did.
    pub stopped: Option<String>,
    /// The metadata records, by name, in file order.
    pub metadata: Vec<Metadata>,
}

/// What every read finds besides the messages.
struct Head {
    profile: String,
    library: String,
    metadata: Vec<Metadata>,
    truncated: bool,
    stopped: Option<String>,
}

impl Bag {
    /// Reads `path` (a directory is a rosbag2 bag: its single `.mcap` file),
    /// holding its messages, at most [`MAX_HELD_BYTES`] of them.
    pub fn read(path: &Path) -> Result<Self, BagError> {
        Self::read_holding(path, MAX_HELD_BYTES)
    }

    /// [`Bag::read`] holding at most `limit` message bytes: a bag whose
    /// messages hold more is an error (a cut one is read up to there).
    pub fn read_holding(path: &Path, limit: u64) -> Result<Self, BagError> {
        let (file, f, len) = crate::source::open(path)?;
        Self::collect(&Source::file(&f, len), file, limit)
    }

    /// Reads `path` as [`Bag::read`] does, but passes each message to `each`
    /// (in file order) and holds none: memory stays within a few records
    /// ([`MAX_RECORD_BYTES`]) however large the file or what its chunks
    /// decompress to.
    pub fn scan(path: &Path, mut each: impl FnMut(MessageRef<'_>)) -> Result<BagSummary, BagError> {
        let (file, f, len) = crate::source::open(path)?;
        let mut topics = BTreeMap::new();
        let mut messages = 0;
        let head = read_source(&Source::file(&f, len), &file, |m| {
            TopicInfo::count(&mut topics, m);
            messages += 1;
            each(m);
            ControlFlow::Continue(())
        })?;
        Ok(BagSummary {
            path: file,
            messages,
            topics,
            profile: head.profile,
            library: head.library,
            truncated: head.truncated,
            stopped: head.stopped,
            metadata: head.metadata,
        })
    }

    /// Reads an MCAP file already in memory, exactly as [`Bag::read`] reads
    /// the file; `path` is only what errors and [`Bag::path`] name. For the
    /// fuzz target `mcap_read`, and for bytes that did not come from a file.
    pub fn from_bytes(buf: &[u8], path: impl Into<PathBuf>) -> Result<Self, BagError> {
        Self::collect(&Source::bytes(buf), path.into(), MAX_HELD_BYTES)
    }

    fn collect(src: &Source<'_>, file: PathBuf, limit: u64) -> Result<Self, BagError> {
        let mut messages = Vec::new();
        let mut held = 0u64;
        let head = read_source(src, &file, |m| {
            held += m.data.len() as u64;
            if held > limit {
                return ControlFlow::Break(format!(
                    "its messages hold more than {limit} bytes, the most read into memory to replay a bag (`convoi bag info` reads a bag of any size)"
                ));
            }
            messages.push(BagMessage {
                topic: m.topic.to_string(),
                schema: m.schema.to_string(),
                encoding: m.encoding.to_string(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: m.data.to_vec(),
            });
            ControlFlow::Continue(())
        })?;
        messages.sort_by_key(|m| m.log_time);
        Ok(Self {
            path: file,
            messages,
            profile: head.profile,
            library: head.library,
            truncated: head.truncated,
            stopped: head.stopped,
            metadata: head.metadata,
        })
    }

    /// Per-topic counts, times and sizes.
    pub fn topics(&self) -> BTreeMap<String, TopicInfo> {
        let mut out = BTreeMap::new();
        for m in &self.messages {
            TopicInfo::count(
                &mut out,
                MessageRef {
                    topic: &m.topic,
                    schema: &m.schema,
                    encoding: &m.encoding,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    data: &m.data,
                },
            );
        }
        out
    }

    /// The messages of `topic`.
    pub fn on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a BagMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }

    /// The entries of the first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }
}

/// Reads `src`: its header, metadata and every message (passed to `each`,
/// which may stop the reading with its reason). A complete file (one with
/// its end magic) that stops early is an error; a cut one is read up to
/// where it stops.
fn read_source(
    src: &Source<'_>,
    file: &Path,
    each: impl FnMut(MessageRef<'_>) -> ControlFlow<String>,
) -> Result<Head, BagError> {
    let mcap_err = |message: String| BagError::Mcap {
        path: file.to_path_buf(),
        message,
    };
    let io = |e: std::io::Error| BagError::Io {
        path: file.to_path_buf(),
        message: e.to_string(),
    };
    let magic = src.get(0, mcap::MAGIC.len() as u64).map_err(io)?;
    if magic != mcap::MAGIC {
        return Err(mcap_err(
            "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
        ));
    }
    let n = src.len();
    let complete = n >= 8 && src.get(n - 8, 8).map_err(io)? == mcap::MAGIC;
    let Survey {
        profile,
        library,
        metadata,
        bad,
    } = crate::survey::survey(src);
    // A chunk the survey refused (too large, or an uncompressed chunk whose
    // records do not fit in it): the messages are read up to it, as from a
    // file cut there.
    let stopped = match bad {
        None => read_messages(src, complete, each),
        Some((at, why)) => read_messages(&src.cut(at), false, each).or(Some(why)),
    };
    if let (Some(why), true) = (&stopped, complete) {
        return Err(mcap_err(why.clone()));
    }
    Ok(Head {
        profile,
        library,
        metadata,
        truncated: !complete,
        stopped,
    })
}

/// Passes every message of `src` to `each` in file order, and says why
/// reading stopped early if it did. What `mcap::MessageStream` does (chunks
/// decompressed, messages linked to their channel and schema, a
/// redefinition that differs is an error; a file without its end magic ends
/// at the data end record), with bounds it lacks: no record may be longer
/// than [`MAX_RECORD_BYTES`] (a length of 2^64 - 1 overflowed, a panic; a
/// huge one in a compressed chunk was allocated and zeroed before anything
/// was decompressed, an abort), no message longer than
/// [`MAX_MESSAGE_BYTES`], and the length-prefixed fields of a record must
/// fit in it ([`parse_checked`]). Only schemas, channels and messages are
/// parsed (a data end record ends the data also inside a chunk, where the
/// format allows none).
fn read_messages(
    src: &Source<'_>,
    complete: bool,
    mut each: impl FnMut(MessageRef<'_>) -> ControlFlow<String>,
) -> Option<String> {
    let options = LinearReaderOptions::default()
        .with_skip_end_magic(!complete)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut channels = ChannelAccumulator::<'static>::default();
    let mut past_data_end = false;
    walk(src, options, |opcode, data| {
        if opcode == op::DATA_END {
            if !complete {
                return ControlFlow::Break(None);
            }
            // The summary repeats schemas and channels: read on to the end magic.
            past_data_end = true;
        }
        if past_data_end || !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
            return ControlFlow::Continue(());
        }
        let added = match parse_checked(opcode, data) {
            Ok(Record::Schema { header, data }) => {
                channels.add_schema(header, Cow::Owned(data.into_owned()))
            }
            Ok(Record::Channel(c)) => channels.add_channel(c),
            Ok(Record::Message { header, data }) => match channels.get(header.channel_id) {
                Some(c) if data.len() > MAX_MESSAGE_BYTES => {
                    return ControlFlow::Break(Some(format!(
                        "a message on {} at log time {} ns: {} bytes, over the {MAX_MESSAGE_BYTES}-byte limit on a message",
                        quoted(&c.topic),
                        header.log_time,
                        data.len()
                    )));
                }
                Some(c) => {
                    let m = MessageRef {
                        topic: &c.topic,
                        schema: c.schema.as_ref().map_or("", |s| s.name.as_str()),
                        encoding: &c.message_encoding,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: &data,
                    };
                    if let ControlFlow::Break(why) = each(m) {
                        return ControlFlow::Break(Some(why));
                    }
                    Ok(())
                }
                None => Err(McapError::UnknownChannel(
                    header.sequence,
                    header.channel_id,
                )),
            },
            Ok(_) => Ok(()),
            Err(why) => return ControlFlow::Break(Some(why)),
        };
        match added {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => ControlFlow::Break(Some(e.to_string())),
        }
    })
}

/// `s` in quotes, cut to 200 characters (with its full length) when longer.
pub(crate) fn quoted(s: &str) -> String {
    let n = s.chars().count();
    if n <= 200 {
        return format!("{s:?}");
    }
    let cut: String = s.chars().take(200).collect();
    format!("{cut:?}… ({n} characters)")
}

/// Feeds `src` to mcap's sans-io reader with `options` and calls `each` with
/// every record (opcode, body) in file order until `each` breaks (with its
/// reason), the reader fails (its error) or the file ends (`None`).
fn walk(
    src: &Source<'_>,
    options: LinearReaderOptions,
    mut each: impl FnMut(u8, &[u8]) -> ControlFlow<Option<String>>,
) -> Option<String> {
    let mut reader = LinearReader::new_with_options(options);
    let mut pos = 0u64;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = usize::try_from(src.len() - pos).map_or(need, |rest| need.min(rest));
                if let Err(e) = src.read_exact_at(pos, reader.insert(n)) {
                    return Some(e.to_string());
                }
                reader.notify_read(n);
                pos += n as u64;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if let ControlFlow::Break(why) = each(opcode, data) {
                    return why;
                }
            }
            Err(McapError::RecordTooLarge { opcode, len }) if opcode == op::MESSAGE => {
                return Some(format!(
                    "a message record of {len} bytes, over the {MAX_MESSAGE_BYTES}-byte limit on a message (opcode 05 length exceeds limit: `{len}`)"
                ));
            }
            Err(e) => return Some(e.to_string()),
        }
    }
    None
}

/// `mcap::parse_record` after checking that the record's length-prefixed
/// strings and maps fit in it: mcap reads them with binrw, which reserves a
/// field's stated length (up to 4 GiB) before reading it, and a failed
/// reservation aborts. For the records read here (header, schema, channel,
/// metadata; a message has none); others are passed to mcap as they are.
pub(crate) fn parse_checked(opcode: u8, data: &[u8]) -> Result<Record<'_>, String> {
    /// A string map: its length in bytes, then key and value strings.
    fn map(rest: &mut &[u8]) -> Option<()> {
        let mut entries = field(rest)?;
        while !entries.is_empty() {
            field(&mut entries)?;
            field(&mut entries)?;
        }
        Some(())
    }
    /// After `skip` fixed bytes, `strings` strings and then `maps` maps.
    fn fits(data: &[u8], skip: usize, strings: usize, maps: usize) -> bool {
        let Some(mut rest) = data.get(skip..) else {
            return false;
        };
        (0..strings).all(|_| field(&mut rest).is_some())
            && (0..maps).all(|_| map(&mut rest).is_some())
    }
    let ok = match opcode {
        op::HEADER => fits(data, 0, 2, 0),
        op::SCHEMA => fits(data, 2, 2, 0),
        op::CHANNEL => fits(data, 4, 2, 1),
        op::METADATA => fits(data, 0, 1, 1),
        _ => true,
    };
    if !ok {
        return Err(format!(
            "record with opcode {opcode:02x}: a length-prefixed field runs past the record's {} bytes",
            data.len()
        ));
    }
    mcap::parse_record(opcode, data).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record: opcode, u64 length, body.
    fn record(opcode: u8, len: u64, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&len.to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    /// `bytes` as a zstd frame of one raw (stored) block.
    fn zstd_stored(bytes: &[u8]) -> Vec<u8> {
        assert!(bytes.len() < 256);
        let mut f = 0xFD2F_B528u32.to_le_bytes().to_vec();
        // Single segment, a 1-byte content size.
        f.extend_from_slice(&[0x20, bytes.len() as u8]);
        // Last block, raw, its size.
        let block = ((bytes.len() as u32) << 3) | 1;
        f.extend_from_slice(&block.to_le_bytes()[..3]);
        f.extend_from_slice(bytes);
        f
    }

    #[test]
    fn a_record_length_of_2_64_minus_1_is_an_error_not_a_panic() {
        // The fuzz target mcap_read's 17 bytes (fuzz/regressions/mcap_read/):
        // mcap's MessageStream added 9 to the length and overflowed.
        let mut buf = mcap::MAGIC.to_vec();
        buf.extend_from_slice(&record(0x01, u64::MAX, &[]));
        let bag = Bag::from_bytes(&buf, "cut.mcap").unwrap();
        assert!(bag.truncated && bag.messages.is_empty());
        let stopped = bag.stopped.unwrap();
        assert!(stopped.contains("exceeds limit"), "{stopped}");
        // The same record in a complete file is an error.
        buf.extend_from_slice(mcap::MAGIC);
        let err = Bag::from_bytes(&buf, "bad.mcap").unwrap_err().to_string();
        assert!(
            err.contains("bad.mcap: MCAP: ") && err.contains("exceeds limit"),
            "{err}"
        );
    }

    #[test]
    fn a_huge_record_in_a_compressed_chunk_is_an_error_not_an_abort() {
        // A message record claiming 1 TiB inside a zstd chunk: mcap's
        // MessageStream allocated and zeroed the claimed length before
        // decompressing anything, and the allocation failure aborted.
        let inner = record(0x05, 1 << 40, &[0; 22]);
        let compressed = zstd_stored(&inner);
        let mut chunk = Vec::new();
        chunk.extend_from_slice(&0u64.to_le_bytes()); // message start time
        chunk.extend_from_slice(&0u64.to_le_bytes()); // message end time
        chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes()); // uncompressed size
        chunk.extend_from_slice(&0u32.to_le_bytes()); // uncompressed crc: none
        chunk.extend_from_slice(&4u32.to_le_bytes());
        chunk.extend_from_slice(b"zstd");
        chunk.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&compressed);
        let mut buf = mcap::MAGIC.to_vec();
        buf.extend_from_slice(&record(0x06, chunk.len() as u64, &chunk));
        let bag = Bag::from_bytes(&buf, "cut.mcap").unwrap();
        assert!(bag.messages.is_empty());
        let stopped = bag.stopped.unwrap();
        assert!(
            stopped.contains("opcode 05 length exceeds limit: `1099511627776`"),
            "{stopped}"
        );
    }

    /// Runs test `name` again in a child process whose address space is
    /// limited to 1 GiB (`ulimit -v`), where a reservation of gigabytes
    /// fails and aborts instead of passing unnoticed as it does here.
    fn in_1_gib(name: &str) -> bool {
        if std::env::var_os("CONVOI_BAG_IN_1_GIB").is_some() {
            return true;
        }
        let exe = std::env::current_exe().unwrap();
        let out = std::process::Command::new("bash")
            .args(["-c", "ulimit -v 1048576 && exec \"$0\" \"$@\""])
            .arg(exe)
            .args(["--exact", name, "--test-threads=1"])
            .env("CONVOI_BAG_IN_1_GIB", "1")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name} under ulimit -v: {:?}\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        false
    }

    #[test]
    fn strings_longer_than_their_record_are_an_error_not_a_4_gib_reservation() {
        if !in_1_gib(
            "reader::tests::strings_longer_than_their_record_are_an_error_not_a_4_gib_reservation",
        ) {
            return;
        }
        // The fuzz target mcap_read's 23 bytes (fuzz/regressions/mcap_read/):
        // a header whose profile claims 0xff003989 bytes. mcap parses strings
        // with binrw, which reserved the claimed length before reading.
        let mut header = mcap::MAGIC.to_vec();
        header.extend_from_slice(&record(0x01, 6, &[0x89, 0x39, 0x00, 0xff, 0x43, 0x41]));
        let bag = Bag::from_bytes(&header, "cut.mcap").unwrap();
        assert_eq!((bag.profile.as_str(), bag.library.as_str()), ("", ""));
        // A schema whose name claims 4 GiB - 1: the message reader's path.
        let mut body = 1u16.to_le_bytes().to_vec();
        body.extend_from_slice(&u32::MAX.to_le_bytes());
        body.extend_from_slice(b"sensor_msgs/msg/LaserScan");
        let mut schema = mcap::MAGIC.to_vec();
        schema.extend_from_slice(&record(0x03, body.len() as u64, &body));
        let bag = Bag::from_bytes(&schema, "cut.mcap").unwrap();
        let stopped = bag.stopped.unwrap();
        assert!(
            stopped.contains("opcode 03: a length-prefixed field runs past"),
            "{stopped}"
        );
        // A channel's metadata map and a metadata record's name, likewise.
        let mut channel = vec![1, 0, 0, 0];
        for s in ["/scan", "cdr"] {
            channel.extend_from_slice(&(s.len() as u32).to_le_bytes());
            channel.extend_from_slice(s.as_bytes());
        }
        channel.extend_from_slice(&8u32.to_le_bytes());
        channel.extend_from_slice(&0xFFFF_FF00u32.to_le_bytes());
        channel.extend_from_slice(b"keyk");
        let mut file = mcap::MAGIC.to_vec();
        file.extend_from_slice(&record(0x04, channel.len() as u64, &channel));
        let mut metadata = 0xFFFF_FF00u32.to_le_bytes().to_vec();
        metadata.extend_from_slice(b"name");
        file.extend_from_slice(&record(0x0C, metadata.len() as u64, &metadata));
        let bag = Bag::from_bytes(&file, "cut.mcap").unwrap();
        assert!(bag.metadata.is_empty());
        assert!(bag.stopped.unwrap().contains("opcode 04"));
    }

    #[test]
    fn a_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_panic() {
        // As the fuzz target mcap_read found it (fuzz/regressions/mcap_read/):
        // mcap subtracted the record's length from the chunk's remaining
        // bytes unchecked (a panic with overflow checks, else the records
        // after the chunk were read as if in it).
        let inner = record(0x05, 100, &[0; 10]);
        let mut chunk = [0u8; 28].to_vec();
        chunk.extend_from_slice(&0u32.to_le_bytes()); // compression: none
        chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&inner);
        let mut buf = mcap::MAGIC.to_vec();
        buf.extend_from_slice(&record(0x06, chunk.len() as u64, &chunk));
        buf.extend_from_slice(&[0; 120]);
        let bag = Bag::from_bytes(&buf, "cut.mcap").unwrap();
        assert!(bag.messages.is_empty());
        assert_eq!(
            bag.stopped.as_deref(),
            Some("the uncompressed chunk at byte 8 holds a record longer than its rest")
        );
        buf.extend_from_slice(mcap::MAGIC);
        let err = Bag::from_bytes(&buf, "bad.mcap").unwrap_err().to_string();
        assert!(err.ends_with("longer than its rest"), "{err}");
        // The chunk record itself cut short by the end of the file, as in
        // the fuzzer's input: its records are read all the same.
        let mut cut = mcap::MAGIC.to_vec();
        cut.extend_from_slice(&record(0x06, 1 << 24, &chunk));
        cut.extend_from_slice(&[0; 120]);
        let bag = Bag::from_bytes(&cut, "cut.mcap").unwrap();
        assert!(bag.stopped.unwrap().ends_with("longer than its rest"));
    }
}
