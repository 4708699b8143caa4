//! The first pass over a bag: its top-level records, walked by their
//! lengths without decompressing anything. It collects the header and the
//! metadata records (they lie between the chunks), and checks each chunk
//! before the reader decompresses it: its uncompressed size within
//! [`MAX_CHUNK_BYTES`], and, in an uncompressed chunk, records that fit in
//! it (mcap does not check that: one longer than the chunk's rest
//! underflowed its count, a panic with overflow checks, else a misreading
//! of what follows).

use crate::reader::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES, Metadata, parse_checked};
use crate::source::Source;
use mcap::records::{Record, op};

/// What the first pass found.
#[derive(Debug, Default)]
pub(crate) struct Survey {
    /// The header record's profile.
    pub profile: String,
    /// The header record's library.
    pub library: String,
    /// The metadata records, in file order.
    pub metadata: Vec<Metadata>,
    /// The byte offset of the first chunk refused, and why.
    pub bad: Option<(u64, String)>,
}

/// Walks `src`'s records up to the footer (or the end of what there is: a
/// cut file ends in a record cut short, and what comes before it counts).
pub(crate) fn survey(src: &Source<'_>) -> Survey {
    let mut s = Survey::default();
    // A header or metadata record that does not parse ends their collection.
    let mut collecting = true;
    let mut at = mcap::MAGIC.len() as u64;
    while let Some(head) = src.get(at, 9).ok().filter(|h| h.len() == 9) {
        let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
        let body_at = at + 9;
        let body_len = len.min(src.len() - body_at);
        match head[0] {
            op::FOOTER => break,
            op::HEADER | op::METADATA if collecting => {
                collecting = body_len <= MAX_RECORD_BYTES as u64
                    && src.get(body_at, body_len).ok().is_some_and(|body| {
                        match parse_checked(head[0], &body) {
                            Ok(Record::Header(h)) => {
                                (s.profile, s.library) = (h.profile, h.library);
                                true
                            }
                            Ok(Record::Metadata(m)) => {
                                s.metadata.push((m.name, m.metadata));
                                true
                            }
                            _ => false,
                        }
                    });
            }
            op::CHUNK => {
                if let Some(why) = check_chunk(src, at, body_len) {
                    s.bad = Some((at, why));
                    break;
                }
            }
            _ => {}
        }
        at = body_at + body_len;
    }
    s
}

/// What is wrong with the chunk record at byte `at` (`body_len` bytes of
/// its body in the file), if anything this pass checks. A chunk cut short
/// by the end of the file is not wrong here: mcap reports that, and every
/// other problem.
fn check_chunk(src: &Source<'_>, at: u64, body_len: u64) -> Option<String> {
    // Start and end time, uncompressed size and crc, the compression's
    // length; then the compression, the compressed size and the records.
    let head = src.get(at + 9, 32).ok().filter(|h| h.len() == 32)?;
    let word = |i: usize| u64::from_le_bytes(head[i..i + 8].try_into().unwrap_or_default());
    let uncompressed = word(16);
    if uncompressed > MAX_CHUNK_BYTES {
        return Some(format!(
            "the chunk at byte {at} claims {uncompressed} bytes uncompressed (its uncompressed_size), over the {MAX_CHUNK_BYTES}-byte limit on a chunk"
        ));
    }
    let compression = u64::from(u32::from_le_bytes(
        head[28..32].try_into().unwrap_or_default(),
    ));
    let header_len = 40 + compression;
    if compression != 0 || header_len > body_len {
        return None;
    }
    let size = src.get(at + 9 + 32, 8).ok().filter(|b| b.len() == 8)?;
    let size = u64::from_le_bytes(size.try_into().unwrap_or_default());
    let data_at = at + 9 + header_len;
    let have = body_len - header_len;
    let mut pos = 0u64;
    while pos < size {
        let after_head = pos + 9;
        if after_head > size {
            return Some(record_past_chunk(at));
        }
        if after_head > have {
            break; // the file ends in the chunk
        }
        let len = src
            .get(data_at + pos + 1, 8)
            .ok()
            .filter(|b| b.len() == 8)?;
        let len = u64::from_le_bytes(len.try_into().unwrap_or_default());
        match after_head.checked_add(len) {
            Some(end) if end <= size => pos = end,
            _ => return Some(record_past_chunk(at)),
        }
        if pos > have {
            break; // the file ends in the record
        }
    }
    None
}

fn record_past_chunk(at: u64) -> String {
    format!("the uncompressed chunk at byte {at} holds a record longer than its rest")
}

/// Takes a `u32`-length-prefixed field off the front of `rest`; `None` if
/// `rest` is shorter than the field.
pub(crate) fn field<'a>(rest: &mut &'a [u8]) -> Option<&'a [u8]> {
    let (len, tail) = rest.split_first_chunk::<4>()?;
    let len = usize::try_from(u32::from_le_bytes(*len)).ok()?;
    let value = tail.get(..len)?;
    *rest = &tail[len..];
    Some(value)
}
