//! Reading a file whole, up to a size limit named in the error: a path that
//! names `/dev/zero`, a FIFO or a huge file is refused instead of read until
//! the machine runs out of memory.

use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest platform file, bytes.
pub const CONFIG_BYTES: u64 = 1 << 20;
/// Largest context catalogue, bytes.
pub const CATALOGUE_BYTES: u64 = 1 << 20;
/// Largest scan JSON (`convoi mark --scan`), bytes.
pub const SCAN_JSON_BYTES: u64 = 16 << 20;
/// Largest path CSV (`convoi compare-paths`), bytes.
pub const PATH_CSV_BYTES: u64 = 64 << 20;
/// Largest camera image file (JPEG or PNG) read from disk.
pub const IMAGE_FILE_BYTES: u64 = 64 << 20;

/// Reads and decodes a camera image file (JPEG or PNG), at most
/// [`IMAGE_FILE_BYTES`], refusing a truncated JPEG
/// ([`convoi_core::camera::decode::decode_rgb`]).
pub fn read_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    use anyhow::Context;
    let bytes = read(path, IMAGE_FILE_BYTES, "image")?;
    convoi_core::camera::decode::decode_rgb(&bytes, None)
        .with_context(|| format!("image {}", path.display()))
}

/// Why a file was not read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// It could not be opened or read.
    #[error("cannot read {what} {}: {message}", path.display())]
    Io {
        /// What the file is (e.g. "platform file").
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The system's reason.
        message: String,
    },
    /// It is larger than the limit.
    #[error("{what} {} is larger than {limit} bytes, the limit for a {what}", path.display())]
    TooLarge {
        /// What the file is.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit: u64,
    },
    /// It is not UTF-8 text.
    #[error("{what} {} is not UTF-8 text", path.display())]
    NotText {
        /// What the file is.
        what: &'static str,
        /// The file.
        path: PathBuf,
    },
}

/// The bytes of `path`, at most `limit` of them.
pub fn read(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, ReadError> {
    let io = |e: std::io::Error| ReadError::Io {
        what,
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut buf = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(io)?;
    if buf.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            what,
            path: path.to_path_buf(),
            limit,
        });
    }
    Ok(buf)
}

/// The text of `path`, at most `limit` bytes of it.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, ReadError> {
    let text = String::from_utf8(read(path, limit, what)?).map_err(|_| ReadError::NotText {
        what,
        path: path.to_path_buf(),
    })?;
    // A UTF-8 byte-order mark (Windows editors, Excel's "CSV UTF-8") is not
    // part of the text: left in, it becomes an invisible character in the
    // first key or column name.
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dev_zero_is_refused_at_the_limit() {
        let e = read(Path::new("/dev/zero"), 1000, "scan JSON").unwrap_err();
        assert_eq!(
            e.to_string(),
            "scan JSON /dev/zero is larger than 1000 bytes, the limit for a scan JSON"
        );
        let e = read_text(Path::new("/nonexistent/x.toml"), 10, "platform file").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("cannot read platform file /nonexistent/x.toml: "),
            "{e}"
        );
    }

    #[test]
    fn a_byte_order_mark_is_not_text() {
        let path = std::env::temp_dir().join(format!("convoi-bom-{}.csv", std::process::id()));
        std::fs::write(&path, "\u{feff}x,y\n1,2\n").unwrap();
        assert_eq!(read_text(&path, 100, "path CSV").unwrap(), "x,y\n1,2\n");
        std::fs::remove_file(&path).ok();
    }
}
