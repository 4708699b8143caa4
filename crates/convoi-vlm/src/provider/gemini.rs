//! Gemini: `POST {base_url}/v1beta/models/{model}:generateContent`, key in `x-goog-api-key`.
//!
//! Request: one user content with an `inline_data {mime_type, data}` part
//! and a text part (the image first, as Google recommends for one image),
//! and `generationConfig {maxOutputTokens, temperature}`. Reply: the text
//! parts of `candidates[0].content.parts` (thought parts left out) and
//! `usageMetadata.{promptTokenCount,candidatesTokenCount,totalTokenCount}`.

use serde::{Deserialize, Serialize};

use super::{Reply, shorten};
use crate::answer::Usage;
use crate::error::FailureReason;
use crate::image::JpegImage;
use crate::settings::ProviderSettings;

#[derive(Serialize)]
pub(super) struct GenerateRequest<'a> {
    contents: [Content<'a>; 1],
    #[serde(rename = "generationConfig")]
    generation_config: GenerationConfig,
}

#[derive(Serialize)]
struct Content<'a> {
    role: &'static str,
    parts: [Part<'a>; 2],
}

#[derive(Serialize)]
#[serde(untagged)]
enum Part<'a> {
    Inline { inline_data: InlineData },
    Text { text: &'a str },
}

#[derive(Serialize)]
struct InlineData {
    mime_type: &'static str,
    data: String,
}

#[derive(Serialize)]
struct GenerationConfig {
    #[serde(rename = "maxOutputTokens")]
    max_output_tokens: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    temperature: Option<f64>,
}

pub(super) fn request<'a>(
    p: &ProviderSettings,
    prompt: &'a str,
    image: &JpegImage,
) -> GenerateRequest<'a> {
    GenerateRequest {
        contents: [Content {
            role: "user",
            parts: [
                Part::Inline {
                    inline_data: InlineData {
                        mime_type: "image/jpeg",
                        data: image.base64(),
                    },
                },
                Part::Text { text: prompt },
            ],
        }],
        generation_config: GenerationConfig {
            max_output_tokens: p.max_tokens,
            temperature: p.temperature,
        },
    }
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct GenerateResponse {
    #[serde(default)]
    candidates: Vec<Candidate>,
    usage_metadata: Option<UsageMetadata>,
    prompt_feedback: Option<PromptFeedback>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct Candidate {
    content: Option<CandidateContent>,
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct CandidateContent {
    #[serde(default)]
    parts: Vec<ResponsePart>,
}

#[derive(Deserialize)]
struct ResponsePart {
    text: Option<String>,
    #[serde(default)]
    thought: bool,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct UsageMetadata {
    prompt_token_count: Option<u64>,
    candidates_token_count: Option<u64>,
    total_token_count: Option<u64>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct PromptFeedback {
    block_reason: Option<String>,
}

pub(super) fn reply(body: &[u8]) -> Result<Reply, FailureReason> {
    let r: GenerateResponse = serde_json::from_slice(body).map_err(|e| {
        FailureReason::Malformed(format!("not a Gemini GenerateContentResponse: {e}"))
    })?;
    let usage = r.usage_metadata.map(|u| Usage {
        prompt_tokens: u.prompt_token_count,
        completion_tokens: u.candidates_token_count,
        total_tokens: u.total_token_count,
    });
    let Some(candidate) = r.candidates.into_iter().next() else {
        let why = match r.prompt_feedback.and_then(|f| f.block_reason) {
            Some(reason) => format!("the prompt was blocked ({})", shorten(&reason)),
            None => "no candidates".into(),
        };
        return Err(FailureReason::NoText(why));
    };
    let text: String = candidate
        .content
        .map(|c| c.parts)
        .unwrap_or_default()
        .into_iter()
        .filter(|p| !p.thought)
        .filter_map(|p| p.text)
        .collect();
    if text.trim().is_empty() {
        let finish = candidate.finish_reason.unwrap_or_else(|| "none".into());
        return Err(FailureReason::NoText(format!(
            "candidate without text (finishReason {finish})"
        )));
    }
    Ok(Reply { text, usage })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_text_parts_and_usage() {
        let body = br#"{"candidates":[{"content":{"parts":[{"text":"thinking","thought":true},{"text":"[4, "},{"text":"9]"}],"role":"model"},"finishReason":"STOP","index":0}],"usageMetadata":{"promptTokenCount":270,"candidatesTokenCount":7,"totalTokenCount":277},"modelVersion":"gemini-2.5-flash"}"#;
        let r = reply(body).unwrap();
        assert_eq!(r.text, "[4, 9]");
        assert_eq!(
            r.usage,
            Some(Usage {
                prompt_tokens: Some(270),
                completion_tokens: Some(7),
                total_tokens: Some(277)
            })
        );
    }

    #[test]
    fn explains_missing_text() {
        let e = reply(br#"{"promptFeedback":{"blockReason":"SAFETY"}}"#);
        assert!(
            matches!(e, Err(FailureReason::NoText(ref s)) if s.contains("SAFETY")),
            "{e:?}"
        );
        let e =
            reply(br#"{"candidates":[{"content":{"role":"model"},"finishReason":"MAX_TOKENS"}]}"#);
        assert!(
            matches!(e, Err(FailureReason::NoText(ref s)) if s.contains("MAX_TOKENS")),
            "{e:?}"
        );
        assert!(matches!(reply(b"<html>"), Err(FailureReason::Malformed(_))));
    }
}
