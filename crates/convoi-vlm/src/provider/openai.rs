//! OpenAI chat completions: `POST {base_url}/chat/completions`.
//!
//! Request: one user message whose content is a text part and an
//! `image_url` part holding `data:image/jpeg;base64,…`. Reply:
//! `choices[0].message.content` (a string, or text parts on some servers)
//! and `usage.{prompt,completion,total}_tokens`.

use convoi_core::config::MaxTokensKey;
use serde::{Deserialize, Serialize};

use super::{Reply, shorten};
use crate::answer::Usage;
use crate::error::FailureReason;
use crate::image::JpegImage;
use crate::settings::ProviderSettings;

#[derive(Serialize)]
pub(super) struct ChatRequest<'a> {
    model: &'a str,
    messages: [Message<'a>; 1],
    #[serde(skip_serializing_if = "Option::is_none")]
    max_tokens: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_completion_tokens: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    temperature: Option<f64>,
    stream: bool,
}

#[derive(Serialize)]
struct Message<'a> {
    role: &'static str,
    content: [Part<'a>; 2],
}

#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Part<'a> {
    Text { text: &'a str },
    ImageUrl { image_url: ImageUrl },
}

#[derive(Serialize)]
struct ImageUrl {
    url: String,
}

pub(super) fn request<'a>(
    p: &'a ProviderSettings,
    prompt: &'a str,
    image: &JpegImage,
) -> ChatRequest<'a> {
    let (max_tokens, max_completion_tokens) = match p.max_tokens_key {
        MaxTokensKey::MaxTokens => (Some(p.max_tokens), None),
        MaxTokensKey::MaxCompletionTokens => (None, Some(p.max_tokens)),
    };
    ChatRequest {
        model: &p.model,
        messages: [Message {
            role: "user",
            content: [
                Part::Text { text: prompt },
                Part::ImageUrl {
                    image_url: ImageUrl {
                        url: image.data_url(),
                    },
                },
            ],
        }],
        max_tokens,
        max_completion_tokens,
        temperature: p.temperature,
        stream: false,
    }
}

#[derive(Deserialize)]
struct ChatResponse {
    #[serde(default)]
    choices: Vec<Choice>,
    usage: Option<ChatUsage>,
    error: Option<serde_json::Value>,
}

#[derive(Deserialize)]
struct Choice {
    message: Option<ChoiceMessage>,
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct ChoiceMessage {
    content: Option<serde_json::Value>,
    refusal: Option<String>,
}

#[derive(Deserialize)]
struct ChatUsage {
    prompt_tokens: Option<u64>,
    completion_tokens: Option<u64>,
    total_tokens: Option<u64>,
}

pub(super) fn reply(body: &[u8]) -> Result<Reply, FailureReason> {
    let r: ChatResponse = serde_json::from_slice(body)
        .map_err(|e| FailureReason::Malformed(format!("not an OpenAI chat completion: {e}")))?;
    let usage = r.usage.map(|u| Usage {
        prompt_tokens: u.prompt_tokens,
        completion_tokens: u.completion_tokens,
        total_tokens: u.total_tokens,
    });
    let Some(choice) = r.choices.into_iter().next() else {
        let why = match r.error {
            Some(e) => format!("no choices; error: {}", shorten(&e.to_string())),
            None => "no choices".to_string(),
        };
        return Err(FailureReason::Malformed(why));
    };
    let finish = choice.finish_reason.unwrap_or_else(|| "none".into());
    let message = choice.message.ok_or_else(|| {
        FailureReason::Malformed(format!("choice without message (finish_reason {finish})"))
    })?;
    let text = match message.content {
        Some(serde_json::Value::String(s)) => s,
        Some(serde_json::Value::Array(parts)) => parts
            .iter()
            .filter_map(|p| p.get("text").and_then(|t| t.as_str()))
            .collect::<Vec<_>>()
            .join(""),
        Some(serde_json::Value::Null) | None => String::new(),
        Some(other) => {
            return Err(FailureReason::Malformed(format!(
                "message.content is neither text nor parts: {}",
                shorten(&other.to_string())
            )));
        }
    };
    if text.trim().is_empty() {
        let why = match message.refusal {
            Some(r) => format!("the model refused: {}", shorten(&r)),
            None => format!("empty message.content (finish_reason {finish})"),
        };
        return Err(FailureReason::NoText(why));
    }
    Ok(Reply { text, usage })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_content_and_usage() {
        let body = br#"{"id":"x","object":"chat.completion","choices":[{"index":0,"message":{"role":"assistant","content":"[3, 7]"},"finish_reason":"stop"}],"usage":{"prompt_tokens":812,"completion_tokens":6,"total_tokens":818}}"#;
        let r = reply(body).unwrap();
        assert_eq!(r.text, "[3, 7]");
        assert_eq!(
            r.usage,
            Some(Usage {
                prompt_tokens: Some(812),
                completion_tokens: Some(6),
                total_tokens: Some(818)
            })
        );
        let parts = br#"{"choices":[{"message":{"content":[{"type":"text","text":"[1,"},{"type":"text","text":" 2]"}]}}]}"#;
        assert_eq!(reply(parts).unwrap().text, "[1, 2]");
    }

    #[test]
    fn explains_missing_text() {
        let e = reply(br#"{"choices":[{"message":{"content":null},"finish_reason":"length"}]}"#);
        assert!(
            matches!(e, Err(FailureReason::NoText(ref s)) if s.contains("length")),
            "{e:?}"
        );
        let e = reply(br#"{"choices":[{"message":{"content":null,"refusal":"no"}}]}"#);
        assert!(
            matches!(e, Err(FailureReason::NoText(ref s)) if s.contains("refused")),
            "{e:?}"
        );
        assert!(matches!(
            reply(b"{\"choices\": [}"),
            Err(FailureReason::Malformed(_))
        ));
        assert!(matches!(reply(b"{}"), Err(FailureReason::Malformed(_))));
    }
}
