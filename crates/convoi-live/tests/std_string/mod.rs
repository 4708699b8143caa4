//! `std_msgs/msg/String`, the message the live-view tests publish: its type
//! name, its ros2msg definition and its CDR, written by hand.
#![allow(dead_code)]

/// The type name.
pub const STRING_TYPE: &str = "std_msgs/msg/String";
/// Its ros2msg definition.
pub const STRING_DEFINITION: &str = "# A plain string.\nstring data\n";

/// std_msgs/msg/String as CDR, by hand: encapsulation header (CDR little
/// endian), u32 length counting the NUL, the bytes, the NUL.
pub fn cdr_string(s: &str) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    let len = u32::try_from(s.len() + 1).expect("short string");
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    out.push(0);
    out
}
