//! `Fetcher` against a real HTTP server on 127.0.0.1 (tests/common).

mod common;

use common::{Mode, Server};
use convoi_models::{
    FetchOptions, Fetcher, FileState, ModelEntry, ModelsError, NoProgress, Obtained, Progress,
    Role, file_state, sha256_bytes,
};
use std::path::Path;
use std::time::Duration;

/// A deterministic "model" of 300 000 bytes (several body chunks).
fn body() -> Vec<u8> {
    (0..300_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect()
}

fn entry(url: String, body: &[u8]) -> ModelEntry {
    ModelEntry {
        name: "tiny".into(),
        role: Role::Vision,
        url,
        size: Some(body.len() as u64),
        sha256: Some(sha256_bytes(body)),
    }
}

fn fetcher() -> Fetcher {
    Fetcher::new(FetchOptions {
        allow_unverified: false,
        connect_timeout: Duration::from_secs(5),
        idle_timeout: Duration::from_secs(5),
    })
}

/// Records what the library reports.
#[derive(Default)]
struct Log {
    begins: Vec<(u64, Option<u64>)>,
    advanced: u64,
    notes: Vec<String>,
    verifying: usize,
    ends: usize,
}

impl Progress for Log {
    fn begin(&mut self, _: &str, offset: u64, total: Option<u64>) {
        self.begins.push((offset, total));
    }
    fn advance(&mut self, bytes: u64) {
        self.advanced += bytes;
    }
    fn verifying(&mut self, _: &str) {
        self.verifying += 1;
    }
    fn note(&mut self, message: &str) {
        self.notes.push(message.to_string());
    }
    fn end(&mut self) {
        self.ends += 1;
    }
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[tokio::test]
async fn full_download_is_verified_and_put_in_place() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let mut log = Log::default();
    let got = fetcher().fetch(&e, dir.path(), &mut log).await.unwrap();
    assert_eq!(got.obtained, Obtained::Downloaded { resumed_from: 0 });
    assert!(got.verified);
    assert_eq!(got.bytes, body.len() as u64);
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    assert_eq!(files(dir.path()), vec!["tiny.onnx"]);
    assert_eq!(log.begins, vec![(0, Some(body.len() as u64))]);
    assert_eq!(log.advanced, body.len() as u64);
    assert_eq!((log.verifying, log.ends), (1, 1));
    let served = server.log();
    assert_eq!(served.len(), 1);
    assert_eq!(served[0].target, "/m.onnx");
    assert_eq!(served[0].range, None);
    assert_eq!(file_state(&e, dir.path()).unwrap(), FileState::Verified);

    // Already there and verified: skipped, no request.
    let again = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap();
    assert_eq!(again.obtained, Obtained::AlreadyPresent);
    assert_eq!(server.log().len(), 1);
}

#[tokio::test]
async fn a_partial_download_is_resumed_with_a_range_request() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let kept = 123_457;
    std::fs::write(dir.path().join("tiny.onnx.part"), &body[..kept]).unwrap();
    assert_eq!(
        file_state(&e, dir.path()).unwrap(),
        FileState::Partial { bytes: kept as u64 }
    );
    let mut log = Log::default();
    let got = fetcher().fetch(&e, dir.path(), &mut log).await.unwrap();
    assert_eq!(
        got.obtained,
        Obtained::Downloaded {
            resumed_from: kept as u64
        }
    );
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    assert_eq!(files(dir.path()), vec!["tiny.onnx"]);
    let served = server.log();
    assert_eq!(served.len(), 1);
    assert_eq!(served[0].range.as_deref(), Some("bytes=123457-"));
    assert_eq!(served[0].status, 206);
    assert_eq!(served[0].sent, body.len() - kept, "only the rest was sent");
    assert_eq!(log.begins, vec![(kept as u64, Some(body.len() as u64))]);
    assert_eq!(log.advanced, (body.len() - kept) as u64);
}

#[tokio::test]
async fn an_interrupted_download_resumes_on_the_next_run() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::CutAt(100_000), Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    assert!(
        matches!(
            err,
            ModelsError::Http { .. } | ModelsError::Incomplete { .. }
        ),
        "{err}"
    );
    assert_eq!(files(dir.path()), vec!["tiny.onnx.part"]);
    let part = std::fs::metadata(dir.path().join("tiny.onnx.part"))
        .unwrap()
        .len() as usize;
    assert!(part > 0 && part <= 100_000, "{part}");
    fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap();
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    let served = server.log();
    assert_eq!(served[1].range, Some(format!("bytes={part}-")));
    assert_eq!(served[1].sent, body.len() - part);
}

#[tokio::test]
async fn a_server_ignoring_range_means_a_clean_restart() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::IgnoreRange]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    // A partial file with the right length but wrong bytes: appending the full body would be wrong twice over.
    std::fs::write(dir.path().join("tiny.onnx.part"), vec![0xAA; 50_000]).unwrap();
    let mut log = Log::default();
    let got = fetcher().fetch(&e, dir.path(), &mut log).await.unwrap();
    assert_eq!(got.obtained, Obtained::Downloaded { resumed_from: 0 });
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    assert_eq!(files(dir.path()), vec!["tiny.onnx"]);
    let served = server.log();
    assert_eq!(served[0].range.as_deref(), Some("bytes=50000-"));
    assert_eq!(served[0].status, 200);
    assert!(
        log.notes.iter().any(|n| n.contains("ignored the range")),
        "{:?}",
        log.notes
    );
}

#[tokio::test]
async fn a_partial_larger_than_the_file_restarts_from_zero() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    std::fs::write(
        dir.path().join("tiny.onnx.part"),
        vec![1u8; body.len() + 10],
    )
    .unwrap();
    let mut log = Log::default();
    fetcher().fetch(&e, dir.path(), &mut log).await.unwrap();
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    assert_eq!(server.log()[0].range, None);
    assert!(
        log.notes.iter().any(|n| n.contains("restarting from zero")),
        "{:?}",
        log.notes
    );
}

#[tokio::test]
async fn a_refused_range_restarts_from_zero() {
    // The manifest does not know the size, so a partial as long as the file is resumed past the end: 416.
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let mut e = entry(server.url("m.onnx"), &body);
    e.size = None;
    std::fs::write(dir.path().join("tiny.onnx.part"), &body).unwrap();
    fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap();
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    let served = server.log();
    assert_eq!((served[0].status, served[1].status), (416, 200));
    assert_eq!(served[1].range, None);
}

#[tokio::test]
async fn corrupted_content_is_refused_and_nothing_is_left() {
    let body = body();
    let mut bad = body.clone();
    bad[200_000] ^= 0x01;
    let server = Server::start(bad.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    let text = err.to_string();
    let expected = sha256_bytes(&body);
    let actual = sha256_bytes(&bad);
    assert!(
        matches!(err, ModelsError::ChecksumMismatch { .. }),
        "{text}"
    );
    assert!(
        text.contains("tiny.onnx") && text.contains(&expected) && text.contains(&actual),
        "{text}"
    );
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
}

#[tokio::test]
async fn a_present_file_that_does_not_verify_is_downloaded_again() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let mut wrong = body.clone();
    wrong[0] ^= 0xFF;
    std::fs::write(dir.path().join("tiny.onnx"), &wrong).unwrap();
    assert!(matches!(
        file_state(&e, dir.path()).unwrap(),
        FileState::WrongChecksum { .. }
    ));
    let got = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap();
    assert_eq!(got.obtained, Obtained::Downloaded { resumed_from: 0 });
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
}

#[tokio::test]
async fn a_size_mismatch_is_refused() {
    let body = body();
    let longer: Vec<u8> = body.iter().copied().chain([0u8; 10]).collect();
    let server = Server::start(longer.clone(), vec![Mode::Serve, Mode::NoLength]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    // Announced by Content-Length: refused before anything is written.
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ModelsError::SizeMismatch { .. }), "{text}");
    assert!(text.contains("300000") && text.contains("300010"), "{text}");
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
    // Not announced: stopped as soon as it is longer, and deleted.
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    assert!(matches!(err, ModelsError::TooLong { .. }), "{err}");
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
}

#[tokio::test]
async fn an_entry_without_checksum_is_refused_unless_allowed() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::Serve]).await;
    let dir = tempfile::tempdir().unwrap();
    let mut e = entry(server.url("m.onnx"), &body);
    e.sha256 = None;
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ModelsError::Unverified { .. }), "{text}");
    assert!(
        text.contains("tiny") && text.contains("--allow-unverified"),
        "{text}"
    );
    assert!(server.log().is_empty(), "no request without the flag");
    assert!(files(dir.path()).is_empty());

    let allowing = Fetcher::new(FetchOptions {
        allow_unverified: true,
        ..FetchOptions::default()
    });
    let got = allowing
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap();
    assert!(!got.verified);
    assert_eq!(got.sha256, sha256_bytes(&body), "the digest to pin");
    assert_eq!(std::fs::read(dir.path().join("tiny.onnx")).unwrap(), body);
    assert_eq!(
        file_state(&e, dir.path()).unwrap(),
        FileState::Unverifiable {
            sha256: sha256_bytes(&body)
        }
    );
}

#[tokio::test]
async fn not_found_names_the_url_and_status() {
    let server = Server::start(Vec::new(), vec![Mode::Status(404)]).await;
    let dir = tempfile::tempdir().unwrap();
    let url = server.url("missing/model.onnx");
    let e = entry(url.clone(), b"x");
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, ModelsError::HttpStatus { status: 404, .. }),
        "{text}"
    );
    assert!(text.contains(&url) && text.contains("404"), "{text}");
    assert!(files(dir.path()).is_empty());
}

#[tokio::test]
async fn a_stalled_server_times_out_and_the_partial_is_kept() {
    let body = body();
    let server = Server::start(body.clone(), vec![Mode::StallAt(70_000)]).await;
    let dir = tempfile::tempdir().unwrap();
    let e = entry(server.url("m.onnx"), &body);
    let quick = Fetcher::new(FetchOptions {
        allow_unverified: false,
        connect_timeout: Duration::from_secs(2),
        idle_timeout: Duration::from_millis(500),
    });
    let started = std::time::Instant::now();
    let err = quick
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    let elapsed = started.elapsed();
    assert!(elapsed < Duration::from_secs(10), "{elapsed:?}");
    let text = err.to_string();
    assert!(
        text.contains("timed out") || text.contains("time"),
        "{text}"
    );
    // What arrived is kept for the next run.
    assert_eq!(files(dir.path()), vec!["tiny.onnx.part"]);
}

#[tokio::test]
async fn a_closed_port_is_an_error_naming_the_url() {
    // Bind and drop to get a port nothing listens on.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = tempfile::tempdir().unwrap();
    let url = format!("http://127.0.0.1:{port}/m.onnx");
    let e = entry(url.clone(), b"x");
    let err = fetcher()
        .fetch(&e, dir.path(), &mut NoProgress)
        .await
        .unwrap_err();
    assert!(matches!(err, ModelsError::Http { .. }), "{err}");
    assert!(err.to_string().contains(&url), "{err}");
}
