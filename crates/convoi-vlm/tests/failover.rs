//! The ordered provider list: when one fails or times out, the next is
//! tried, and each failure is recorded with its reason.

mod common;

use std::time::Duration;

use common::*;
use convoi_core::config::ProviderKind;
use convoi_vlm::{FailureReason, FlowSettings, ParseError, VlmError};

fn no_retries() -> FlowSettings {
    FlowSettings {
        max_retries: 0,
        ..fast_flow()
    }
}

#[tokio::test]
async fn a_failing_provider_fails_over_to_the_next() {
    bounded(async {
        let down = Server::start(vec![Reply::new(503, "overloaded")]).await;
        let backup = Server::start(vec![ok(ProviderKind::Gemini, "[2, 5]")]).await;
        let c = client(
            vec![
                provider(ProviderKind::Openai, &down, Some(KEY)),
                provider(ProviderKind::Gemini, &backup, Some(KEY)),
            ],
            no_retries(),
        );
        let a = c.ask(query(6)).await.expect("the second provider answers");
        assert_eq!(a.numbers, [2, 5]);
        assert_eq!(a.provider, "gemini test");
        assert_eq!(a.failovers.len(), 1);
        let f = &a.failovers[0];
        assert_eq!(f.provider, "openai test");
        assert_eq!(f.attempts, 1);
        assert_eq!(
            f.reason,
            FailureReason::Status {
                status: 503,
                message: "overloaded".into()
            }
        );
    })
    .await;
}

#[tokio::test]
async fn unreachable_slow_and_unusable_providers_are_skipped_in_order() {
    bounded(async {
        // A port with nobody listening.
        let closed = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
            l.local_addr().expect("addr")
        };
        let slow = Server::start(vec![
            ok(ProviderKind::Openai, "[1]").delayed(Duration::from_secs(8)),
        ])
        .await;
        let nonsense = Server::start(vec![ok(ProviderKind::Openai, "[40, 41]")]).await;
        let good = Server::start(vec![ok(ProviderKind::Openai, "[3]")]).await;
        let mut unreachable = provider(ProviderKind::Openai, &good, None);
        unreachable.label = "unreachable".into();
        unreachable.base_url = format!("http://{closed}/v1");
        let mut p_slow = provider(ProviderKind::Openai, &slow, None);
        p_slow.label = "slow".into();
        let mut p_nonsense = provider(ProviderKind::Openai, &nonsense, None);
        p_nonsense.label = "nonsense".into();
        let c = client(
            vec![
                unreachable,
                p_slow,
                p_nonsense,
                provider(ProviderKind::Openai, &good, None),
            ],
            no_retries(),
        );
        let a = c.ask(query(6)).await.expect("the last provider answers");
        assert_eq!(a.numbers, [3]);
        assert_eq!(a.provider, "openai test");
        let trail: Vec<_> = a.failovers.iter().map(|f| f.provider.as_str()).collect();
        assert_eq!(trail, ["unreachable", "slow", "nonsense"]);
        assert!(
            matches!(a.failovers[0].reason, FailureReason::Connect(_)),
            "{}",
            a.failovers[0]
        );
        assert_eq!(
            a.failovers[1].reason,
            FailureReason::Timeout(Duration::from_secs(2))
        );
        assert!(matches!(
            a.failovers[2].reason,
            FailureReason::Answer(ParseError::NoneValid { .. })
        ));
        assert_eq!(a.failovers[2].raw.as_deref(), Some("[40, 41]"));
        assert!(a.latency >= Duration::from_millis(1900), "{:?}", a.latency);
    })
    .await;
}

#[tokio::test]
async fn when_every_provider_fails_each_reason_is_given() {
    bounded(async {
        let a = Server::start(vec![Reply::new(500, "boom")]).await;
        let b = Server::start(vec![Reply::new(200, "not json")]).await;
        let c = client(
            vec![
                provider(ProviderKind::Openai, &a, None),
                provider(ProviderKind::Gemini, &b, None),
            ],
            no_retries(),
        );
        let err = c.ask(query(6)).await.unwrap_err();
        let VlmError::AllFailed(failures) = &err else {
            panic!("{err:?}");
        };
        assert_eq!(failures.len(), 2);
        assert_eq!(failures[0].provider, "openai test");
        assert_eq!(failures[1].provider, "gemini test");
        let s = err.to_string();
        assert!(s.contains("openai test (1 request): HTTP 500: boom"), "{s}");
        assert!(
            s.contains("gemini test (1 request): malformed response"),
            "{s}"
        );
    })
    .await;
}

#[tokio::test]
async fn no_provider_and_no_marker_are_errors() {
    let c = client(vec![], fast_flow());
    assert_eq!(c.ask(query(6)).await.unwrap_err(), VlmError::NoProviders);
    let server = Server::start(vec![ok(ProviderKind::Openai, "[1]")]).await;
    let c = client(
        vec![provider(ProviderKind::Openai, &server, None)],
        fast_flow(),
    );
    assert_eq!(
        c.ask(query(0)).await.unwrap_err(),
        VlmError::Markers(ParseError::NoMarkers)
    );
    assert!(server.requests().is_empty());
}
