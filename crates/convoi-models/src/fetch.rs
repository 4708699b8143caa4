//! Downloading one manifest entry: `DIR/NAME.onnx.part`, resumed with an HTTP
//! Range request when a partial file exists, restarted from zero when the
//! server ignores the range or the partial cannot be right, checked against
//! the manifest's size and sha256, and only then renamed to `DIR/NAME.onnx`.
//!
//! The file I/O is blocking (`std::fs`) between awaits: run this from a
//! command-line tool or a blocking-friendly task, not on a busy async worker.

use crate::error::ModelsError;
use crate::manifest::ModelEntry;
use crate::verify::{file_len, sha256_file};
use convoi_core::net::{error_chain, is_loopback_url};
use reqwest::StatusCode;
use reqwest::header::{CONTENT_RANGE, RANGE};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What a download reports as it goes; the library draws nothing itself.
pub trait Progress {
    /// Bytes start arriving for `name`: `offset` bytes are already on disk, `total` is the whole file if known.
    fn begin(&mut self, name: &str, offset: u64, total: Option<u64>);
    /// `bytes` more arrived.
    fn advance(&mut self, bytes: u64);
    /// The whole file is being hashed.
    fn verifying(&mut self, name: &str);
    /// Something the user should know (a restart, a re-download).
    fn note(&mut self, message: &str);
    /// Done with this entry (successfully or not).
    fn end(&mut self);
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn begin(&mut self, _: &str, _: u64, _: Option<u64>) {}
    fn advance(&mut self, _: u64) {}
    fn verifying(&mut self, _: &str) {}
    fn note(&mut self, _: &str) {}
    fn end(&mut self) {}
}

/// How downloads behave.
#[derive(Debug, Clone)]
pub struct FetchOptions {
    /// Download entries without a sha256 (and report the digest) instead of refusing them.
    pub allow_unverified: bool,
    /// Longest wait for a TCP/TLS connection.
    pub connect_timeout: Duration,
    /// Longest wait for the response headers or for the next piece of the body.
    pub idle_timeout: Duration,
}

impl Default for FetchOptions {
    fn default() -> Self {
        Self {
            allow_unverified: false,
            connect_timeout: Duration::from_secs(30),
            idle_timeout: Duration::from_secs(60),
        }
    }
}

/// How the file came to be there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obtained {
    /// It was already there (and verified, if the entry has a sha256): nothing was downloaded.
    AlreadyPresent,
    /// Downloaded; `resumed_from` bytes came from an earlier partial download.
    Downloaded {
        /// Bytes kept from the partial file (0: downloaded from the start).
        resumed_from: u64,
    },
}

/// A model file in place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fetched {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its sha256 (lower-case hex).
    pub sha256: String,
    /// Whether the sha256 was checked against the manifest (false only with `allow_unverified`).
    pub verified: bool,
    /// Downloaded now or found in place.
    pub obtained: Obtained,
}

/// Downloads manifest entries.
#[derive(Debug, Clone)]
pub struct Fetcher {
    options: FetchOptions,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ModelsError + '_ {
    move |source| ModelsError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Remove a file that may not exist.
fn remove(path: &Path) -> Result<(), ModelsError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(path)(e)),
        _ => Ok(()),
    }
}

/// The first byte and the total of a `Content-Range: bytes FIRST-LAST/TOTAL` header.
fn content_range(value: &str) -> Option<(u64, Option<u64>)> {
    let spec = value.trim().strip_prefix("bytes ")?;
    let (range, total) = spec.split_once('/')?;
    let (first, _) = range.split_once('-')?;
    let total = if total.trim() == "*" {
        None
    } else {
        Some(total.trim().parse().ok()?)
    };
    Some((first.trim().parse().ok()?, total))
}

impl Fetcher {
    /// A fetcher with these options.
    pub fn new(options: FetchOptions) -> Self {
        Self { options }
    }

    fn client(&self, url: &str) -> Result<reqwest::Client, ModelsError> {
        crate::tls::install_provider();
        let mut builder = reqwest::Client::builder()
            .connect_timeout(self.options.connect_timeout)
            .read_timeout(self.options.idle_timeout)
            .user_agent(concat!("convoi/", env!("CARGO_PKG_VERSION")));
        if is_loopback_url(url) {
            builder = builder.no_proxy();
        }
        builder.build().map_err(|e| ModelsError::Http {
            url: url.to_string(),
            message: error_chain(&e),
        })
    }

    /// Make sure `entry` is in `dir` as `NAME.onnx` and matches the manifest.
    pub async fn fetch(
        &self,
        entry: &ModelEntry,
        dir: &Path,
        progress: &mut dyn Progress,
    ) -> Result<Fetched, ModelsError> {
        let result = self.fetch_inner(entry, dir, progress).await;
        progress.end();
        result
    }

    async fn fetch_inner(
        &self,
        entry: &ModelEntry,
        dir: &Path,
        progress: &mut dyn Progress,
    ) -> Result<Fetched, ModelsError> {
        if entry.sha256.is_none() && !self.options.allow_unverified {
            return Err(ModelsError::Unverified {
                name: entry.name.clone(),
            });
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let dest = entry.path_in(dir);
        if dest.is_file() {
            let len = file_len(&dest)?;
            if entry.size.is_none_or(|s| s == len) {
                progress.verifying(&entry.name);
                let actual = sha256_file(&dest)?;
                match &entry.sha256 {
                    Some(expected) if *expected != actual => progress.note(&format!(
                        "{} is there but its sha256 is {actual}, not {expected}: downloading it again",
                        dest.display()
                    )),
                    _ => {
                        return Ok(Fetched {
                            path: dest,
                            bytes: len,
                            sha256: actual,
                            verified: entry.sha256.is_some(),
                            obtained: Obtained::AlreadyPresent,
                        });
                    }
                }
            } else if let Some(size) = entry.size {
                progress.note(&format!(
                    "{} is there but has {len} bytes, not {size}: downloading it again",
                    dest.display()
                ));
            }
        }
        let part = entry.part_path_in(dir);
        let resumed_from = self.download(entry, &part, progress).await?;
        progress.verifying(&entry.name);
        let actual = sha256_file(&part)?;
        if let Some(expected) = &entry.sha256
            && *expected != actual
        {
            remove(&part)?;
            return Err(ModelsError::ChecksumMismatch {
                file: dest,
                expected: expected.clone(),
                actual,
            });
        }
        let bytes = file_len(&part)?;
        std::fs::rename(&part, &dest).map_err(io(&dest))?;
        Ok(Fetched {
            path: dest,
            bytes,
            sha256: actual,
            verified: entry.sha256.is_some(),
            obtained: Obtained::Downloaded { resumed_from },
        })
    }

    /// Download into `part` (resuming if it exists); returns the bytes kept from before.
    async fn download(
        &self,
        entry: &ModelEntry,
        part: &Path,
        progress: &mut dyn Progress,
    ) -> Result<u64, ModelsError> {
        let url = entry.url.as_str();
        let mut offset = if part.is_file() { file_len(part)? } else { 0 };
        if let Some(size) = entry.size {
            if offset > size {
                progress.note(&format!(
                    "{} has {offset} bytes, more than the expected {size}: restarting from zero",
                    part.display()
                ));
                remove(part)?;
                offset = 0;
            } else if offset == size {
                // Complete already: only the verification is left.
                return Ok(offset);
            }
        }
        let client = self.client(url)?;
        let idle = self.options.idle_timeout;
        let timeout = || ModelsError::Timeout {
            url: url.to_string(),
            seconds: idle.as_secs().max(1),
        };
        let http = |e: reqwest::Error| ModelsError::Http {
            url: url.to_string(),
            message: error_chain(&e),
        };
        // Two requests at most: the second only after the server refused the range (416).
        for _ in 0..2 {
            let mut request = client.get(url);
            if offset > 0 {
                request = request.header(RANGE, format!("bytes={offset}-"));
            }
            let mut response = tokio::time::timeout(idle, request.send())
                .await
                .map_err(|_| timeout())?
                .map_err(http)?;
            let status = response.status();
            let remaining: Option<u64>;
            if status == StatusCode::RANGE_NOT_SATISFIABLE && offset > 0 {
                progress.note(&format!(
                    "the server refused to resume at byte {offset}: restarting from zero"
                ));
                remove(part)?;
                offset = 0;
                continue;
            } else if status == StatusCode::PARTIAL_CONTENT {
                let header = response
                    .headers()
                    .get(CONTENT_RANGE)
                    .and_then(|v| v.to_str().ok())
                    .and_then(content_range);
                let Some((first, total)) = header else {
                    return Err(ModelsError::Http {
                        url: url.to_string(),
                        message: "206 Partial Content without a valid Content-Range".into(),
                    });
                };
                if first != offset {
                    return Err(ModelsError::Http {
                        url: url.to_string(),
                        message: format!(
                            "asked to resume at byte {offset}, the server sent from byte {first}"
                        ),
                    });
                }
                if let (Some(size), Some(total)) = (entry.size, total)
                    && size != total
                {
                    return Err(ModelsError::SizeMismatch {
                        file: url.to_string(),
                        expected: size,
                        actual: total,
                    });
                }
                remaining = response.content_length();
            } else if status.is_success() {
                if offset > 0 {
                    progress.note(&format!(
                        "the server ignored the range request (HTTP {}): restarting from zero",
                        status.as_u16()
                    ));
                    offset = 0;
                }
                remaining = response.content_length();
                if let (Some(size), Some(len)) = (entry.size, remaining)
                    && size != len
                {
                    return Err(ModelsError::SizeMismatch {
                        file: url.to_string(),
                        expected: size,
                        actual: len,
                    });
                }
            } else {
                return Err(ModelsError::HttpStatus {
                    url: url.to_string(),
                    status: status.as_u16(),
                });
            }
            let file = if offset == 0 {
                OpenOptions::new()
                    .create(true)
                    .write(true)
                    .truncate(true)
                    .open(part)
            } else {
                OpenOptions::new().append(true).open(part)
            }
            .map_err(io(part))?;
            let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
            let total = entry
                .size
                .or_else(|| remaining.map(|r| r.saturating_add(offset)));
            progress.begin(&entry.name, offset, total);
            let mut written = offset;
            loop {
                let chunk = tokio::time::timeout(idle, response.chunk())
                    .await
                    .map_err(|_| timeout())?;
                let chunk = match chunk {
                    Ok(Some(c)) => c,
                    Ok(None) => break,
                    Err(e) => {
                        // Keep what arrived: the next run resumes from there.
                        out.flush().map_err(io(part))?;
                        return Err(http(e));
                    }
                };
                let n = chunk.len() as u64;
                if let Some(size) = entry.size
                    && written + n > size
                {
                    drop(out);
                    remove(part)?;
                    return Err(ModelsError::TooLong {
                        url: url.to_string(),
                        expected: size,
                    });
                }
                out.write_all(&chunk).map_err(io(part))?;
                written += n;
                progress.advance(n);
            }
            let file = out.into_inner().map_err(|e| io(part)(e.into_error()))?;
            file.sync_all().map_err(io(part))?;
            if let Some(size) = entry.size
                && written < size
            {
                return Err(ModelsError::Incomplete {
                    file: part.to_path_buf(),
                    got: written,
                    expected: size,
                });
            }
            return Ok(offset);
        }
        Err(ModelsError::Http {
            url: url.to_string(),
            message: "the server refused the range request twice".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_range_header() {
        assert_eq!(content_range("bytes 10-99/100"), Some((10, Some(100))));
        assert_eq!(content_range("bytes 10-99/*"), Some((10, None)));
        assert_eq!(content_range("items 1-2/3"), None);
    }
}
