//! Pacing: one query in flight, the minimum interval, cancellation by a
//! newer query or by `cancel`.

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use convoi_core::config::ProviderKind;
use convoi_vlm::{FlowSettings, VlmError};

#[tokio::test]
async fn queries_keep_the_minimum_interval() {
    bounded(async {
        let kind = ProviderKind::Openai;
        let server = Server::start(vec![ok(kind, "[1, 2]")]).await;
        let flow = FlowSettings {
            min_interval: Duration::from_secs(1),
            ..fast_flow()
        };
        let c = client(vec![provider(kind, &server, None)], flow);
        let first = c.ask(query(4)).await.expect("first");
        assert!(
            first.waited < Duration::from_millis(500),
            "{:?}",
            first.waited
        );
        let second = c.ask(query(4)).await.expect("second");
        let reqs = server.requests();
        assert_eq!(reqs.len(), 2);
        let gap = reqs[1].at.duration_since(reqs[0].at);
        assert!(gap >= Duration::from_millis(900), "{gap:?}");
        assert!(
            second.waited >= Duration::from_millis(500),
            "{:?}",
            second.waited
        );
    })
    .await;
}

#[tokio::test]
async fn a_newer_query_supersedes_the_one_in_flight() {
    bounded(async {
        let kind = ProviderKind::Gemini;
        let server = Server::start(vec![
            ok(kind, "[1]").delayed(Duration::from_secs(20)),
            ok(kind, "[2]"),
        ])
        .await;
        let c = Arc::new(client(
            vec![provider(kind, &server, None)],
            fast_flow_long_timeout(),
        ));
        let older = tokio::spawn({
            let c = c.clone();
            async move { c.ask(query(4)).await }
        });
        server.wait_for_requests(1).await;
        let t0 = Instant::now();
        let newer = c.ask(query(4)).await.expect("the newer query answers");
        assert_eq!(newer.numbers, [2]);
        let older = older.await.expect("task");
        assert_eq!(older.unwrap_err(), VlmError::Superseded);
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "the newer query waited for the older one"
        );
        // Only one was in flight: the older request was dropped, not left running.
        let deadline = Instant::now() + Duration::from_secs(10);
        while !server.requests()[0].hung_up {
            assert!(
                Instant::now() < deadline,
                "the superseded request kept its connection"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        assert_eq!(server.requests().len(), 2);
    })
    .await;
}

#[tokio::test]
async fn cancel_stops_the_query_in_flight() {
    bounded(async {
        let kind = ProviderKind::Openai;
        let server = Server::start(vec![ok(kind, "[1]").delayed(Duration::from_secs(20))]).await;
        let c = Arc::new(client(
            vec![provider(kind, &server, None)],
            fast_flow_long_timeout(),
        ));
        let task = tokio::spawn({
            let c = c.clone();
            async move { c.ask(query(4)).await }
        });
        server.wait_for_requests(1).await;
        c.cancel();
        assert_eq!(task.await.expect("task").unwrap_err(), VlmError::Superseded);
    })
    .await;
}

#[tokio::test]
async fn a_superseded_query_waiting_for_its_turn_never_sends() {
    bounded(async {
        let kind = ProviderKind::Openai;
        let server = Server::start(vec![ok(kind, "[1]")]).await;
        let flow = FlowSettings {
            min_interval: Duration::from_secs(2),
            ..fast_flow()
        };
        let c = Arc::new(client(vec![provider(kind, &server, None)], flow));
        c.ask(query(4)).await.expect("first");
        // The second waits for the interval; a third replaces it.
        let second = tokio::spawn({
            let c = c.clone();
            async move { c.ask(query(4)).await }
        });
        tokio::time::sleep(Duration::from_millis(200)).await;
        let third = c.ask(query(4)).await.expect("third");
        assert_eq!(third.numbers, [1]);
        assert_eq!(
            second.await.expect("task").unwrap_err(),
            VlmError::Superseded
        );
        assert_eq!(
            server.requests().len(),
            2,
            "the superseded query sent nothing"
        );
    })
    .await;
}

fn fast_flow_long_timeout() -> FlowSettings {
    FlowSettings {
        timeout: Duration::from_secs(30),
        ..fast_flow()
    }
}
