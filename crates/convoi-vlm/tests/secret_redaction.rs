//! The API key never shows: not in Debug of settings or client, not in
//! errors (even when the server echoes it), not in logs.

mod common;

use std::io::Write;
use std::sync::{Arc, Mutex};

use common::*;
use convoi_core::config::{ProviderKind, VlmProviderEntry, VlmSection};
use convoi_vlm::{FailureReason, VlmClient};
use serde_json::json;

#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn the_key_is_in_no_error_debug_or_log() {
    let logs = Captured::default();
    let writer = logs.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_max_level(tracing::Level::TRACE)
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .finish();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let texts = tracing::subscriber::with_default(subscriber, || {
        rt.block_on(bounded(async {
            // Both servers reject the key and echo it back, as some do.
            let echo = |status| {
                Reply::json(
                    status,
                    json!({"error": {"message": format!("Incorrect API key provided: {KEY}. Find your key at …"), "type": "invalid_request_error"}}),
                )
                .header("X-Echo", KEY)
            };
            let a = Server::start(vec![echo(401)]).await;
            let b = Server::start(vec![echo(500)]).await;
            let providers = vec![
                provider(ProviderKind::Openai, &a, Some(KEY)),
                provider(ProviderKind::Gemini, &b, Some(KEY)),
            ];
            let settings_debug = format!("{providers:?}");
            let c = client(providers, fast_flow());
            let client_debug = format!("{c:?}");
            let err = c.ask(query(6)).await.unwrap_err();
            assert!(a.requests()[0].header("authorization").is_some_and(|h| h.contains(KEY)));
            let convoi_vlm::VlmError::AllFailed(failures) = &err else {
                panic!("{err:?}");
            };
            assert!(matches!(failures[0].reason, FailureReason::Status { status: 401, ref message } if message.contains("[redacted]")));
            vec![settings_debug, client_debug, err.to_string(), format!("{err:?}")]
        }))
    });
    let logs = String::from_utf8_lossy(&logs.0.lock().unwrap()).into_owned();
    assert!(logs.contains("VLM"), "the test captured no logs: {logs}");
    for text in texts.iter().chain([&logs]) {
        assert!(!text.contains(KEY), "the key leaked into: {text}");
    }
    assert!(texts[0].contains("[redacted]"), "{}", texts[0]);
}

#[test]
fn a_client_from_config_keeps_the_key_out_of_debug() {
    let section = VlmSection {
        provider: vec![VlmProviderEntry {
            model: "gpt-4o".into(),
            api_key_env: Some("CONVOI_TEST_KEY".into()),
            ..Default::default()
        }],
        ..Default::default()
    };
    let env = |name: &str| (name == "CONVOI_TEST_KEY").then(|| KEY.into());
    let c = VlmClient::from_config_with_env(&section, &env).expect("client");
    let p = c.providers().next().expect("a provider");
    assert_eq!(p.api_key.as_ref().map(|k| k.expose()), Some(KEY));
    for text in [format!("{c:?}"), format!("{p:?}"), format!("{section:?}")] {
        assert!(!text.contains(KEY), "{text}");
    }
    // A missing variable is named; nothing else is said about it.
    let err = VlmClient::from_config_with_env(&section, &|_| None).unwrap_err();
    assert_eq!(
        err.to_string(),
        "vlm.provider[0]: no API key found: environment variable CONVOI_TEST_KEY is not set"
    );
}

/// A model that echoes the key inside its answer text: the answer's raw text
/// (what the decision stream records) and an unusable answer's raw text
/// both carry `[redacted]` instead.
#[tokio::test]
async fn the_key_echoed_in_an_answer_is_redacted_from_its_raw_text() {
    bounded(async {
        for kind in KINDS {
            let text = format!("Your key is {KEY}. Path: [2, 5]");
            let s = Server::start(vec![ok(kind, &text)]).await;
            let c = client(vec![provider(kind, &s, Some(KEY))], fast_flow());
            let a = c.ask(query(6)).await.expect("answer");
            assert_eq!(a.numbers, [2, 5], "{kind:?}");
            assert!(!a.raw.contains(KEY), "{kind:?}: {}", a.raw);
            assert!(a.raw.contains("[redacted]"), "{kind:?}: {}", a.raw);

            let s = Server::start(vec![ok(kind, &format!("{KEY} [40, 41]"))]).await;
            let c = client(vec![provider(kind, &s, Some(KEY))], fast_flow());
            let e = c.ask(query(6)).await.unwrap_err();
            let shown = format!("{e} {e:?}");
            assert!(!shown.contains(KEY), "{kind:?}: {shown}");
        }
    })
    .await;
}
