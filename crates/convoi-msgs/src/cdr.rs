//! CDR as ROS 2 puts it on the wire: a 4-byte encapsulation header
//! (`00 01 00 00`: plain CDR, little-endian) and the message body, with
//! every value aligned to its size from the start of the body (XCDR1, as
//! rmw_cyclonedds and rmw_fastrtps write ROS messages). Pure functions, used
//! by the tests, the recordings and the fuzzers; the DDS node lets RustDDS do
//! the same.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;
use thiserror::Error;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation header of big-endian plain CDR.
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why bytes are not a message.
#[derive(Debug, Error)]
pub enum CdrError {
    /// Fewer than 4 bytes.
    #[error("{0} bytes: too short for the 4-byte CDR encapsulation header")]
    TooShort(usize),
    /// An encapsulation other than plain CDR.
    #[error(
        "encapsulation {0:02x} {1:02x} is not plain CDR (00 00 big-endian or 00 01 little-endian; XCDR2 and parameter lists are not ROS 2 messages)"
    )]
    Encapsulation(u8, u8),
    /// The body does not decode as the type.
    #[error("CDR body of {type_name}: {message}")]
    Body {
        /// The ROS type.
        type_name: &'static str,
        /// What went wrong.
        message: String,
    },
}

/// Encodes `msg` as little-endian CDR with its encapsulation header.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut out = CDR_LE.to_vec();
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg)?;
    Ok(out)
}

/// Decodes a message of type `T` (named `type_name` in errors) from CDR
/// bytes with their encapsulation header, either byte order.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], type_name: &'static str) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    let result = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(CdrError::Encapsulation(a, b)),
    };
    result.map(|(v, _)| v).map_err(|e| CdrError::Body {
        type_name,
        message: e.to_string(),
    })
}
