//! Each provider's request against the published API: path, headers, JSON
//! body, the image as a JPEG; and a well-formed answer read back.

mod common;

use common::*;
use convoi_core::config::{MaxTokensKey, ProviderKind};
use convoi_vlm::Usage;

#[tokio::test]
async fn openai_request_shape_and_answer() {
    bounded(async {
        let server = Server::start(vec![ok(ProviderKind::Openai, "[3, 7, 8]")]).await;
        let c = client(
            vec![provider(ProviderKind::Openai, &server, Some(KEY))],
            fast_flow(),
        );
        let a = c.ask(query(18)).await.expect("answer");
        assert_eq!(a.numbers, [3, 7, 8]);
        assert_eq!(a.raw, "[3, 7, 8]");
        assert_eq!(a.provider, "openai test");
        assert_eq!(a.attempts, 1);
        assert!(a.failovers.is_empty());
        assert_eq!(
            a.usage,
            Some(Usage {
                prompt_tokens: Some(812),
                completion_tokens: Some(9),
                total_tokens: Some(821)
            })
        );

        let reqs = server.requests();
        assert_eq!(reqs.len(), 1);
        let r = &reqs[0];
        assert_eq!(r.method, "POST");
        assert_eq!(r.target, "/v1/chat/completions");
        assert_eq!(
            r.header("authorization"),
            Some(format!("Bearer {KEY}").as_str())
        );
        assert_eq!(r.header("content-type"), Some("application/json"));
        assert_eq!(r.header("x-goog-api-key"), None);
        let body = r.json();
        assert_eq!(body["model"], "gpt-4o");
        assert_eq!(body["max_tokens"], 64);
        assert_eq!(body["temperature"], 0.0);
        assert_eq!(body["stream"], false);
        assert!(body.get("max_completion_tokens").is_none());
        let messages = body["messages"].as_array().expect("messages");
        assert_eq!(messages.len(), 1);
        assert_eq!(messages[0]["role"], "user");
        let content = messages[0]["content"].as_array().expect("content parts");
        assert_eq!(content.len(), 2);
        assert_eq!(content[0]["type"], "text");
        assert_eq!(content[0]["text"], PROMPT);
        assert_eq!(content[1]["type"], "image_url");
        let url = content[1]["image_url"]["url"].as_str().expect("image url");
        let data = url
            .strip_prefix("data:image/jpeg;base64,")
            .expect("a JPEG data URL");
        assert_is_test_jpeg(data);
    })
    .await;
}

#[tokio::test]
async fn openai_without_key_sends_no_auth_and_can_use_max_completion_tokens() {
    bounded(async {
        let server = Server::start(vec![ok(ProviderKind::Openai, "[1]")]).await;
        let mut p = provider(ProviderKind::Openai, &server, None);
        p.max_tokens_key = MaxTokensKey::MaxCompletionTokens;
        p.temperature = None;
        let c = client(vec![p], fast_flow());
        assert_eq!(c.ask(query(4)).await.expect("answer").numbers, [1]);
        let r = &server.requests()[0];
        assert_eq!(r.header("authorization"), None);
        let body = r.json();
        assert_eq!(body["max_completion_tokens"], 64);
        assert!(body.get("max_tokens").is_none());
        assert!(body.get("temperature").is_none());
    })
    .await;
}

#[tokio::test]
async fn gemini_request_shape_and_answer() {
    bounded(async {
        let server = Server::start(vec![ok(ProviderKind::Gemini, "[4, 10, 16]")]).await;
        let c = client(
            vec![provider(ProviderKind::Gemini, &server, Some(KEY))],
            fast_flow(),
        );
        let a = c.ask(query(18)).await.expect("answer");
        assert_eq!(a.numbers, [4, 10, 16]);
        assert_eq!(a.provider, "gemini test");
        assert_eq!(
            a.usage,
            Some(Usage {
                prompt_tokens: Some(270),
                completion_tokens: Some(9),
                total_tokens: Some(279)
            })
        );

        let r = &server.requests()[0];
        assert_eq!(r.method, "POST");
        // The key travels in the header, never in the URL.
        assert_eq!(r.target, "/v1beta/models/gemini-2.5-flash:generateContent");
        assert_eq!(r.header("x-goog-api-key"), Some(KEY));
        assert_eq!(r.header("authorization"), None);
        assert_eq!(r.header("content-type"), Some("application/json"));
        let body = r.json();
        let contents = body["contents"].as_array().expect("contents");
        assert_eq!(contents.len(), 1);
        assert_eq!(contents[0]["role"], "user");
        let parts = contents[0]["parts"].as_array().expect("parts");
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0]["inline_data"]["mime_type"], "image/jpeg");
        assert_is_test_jpeg(parts[0]["inline_data"]["data"].as_str().expect("data"));
        assert_eq!(parts[1]["text"], PROMPT);
        assert_eq!(body["generationConfig"]["maxOutputTokens"], 64);
        assert_eq!(body["generationConfig"]["temperature"], 0.0);
    })
    .await;
}
