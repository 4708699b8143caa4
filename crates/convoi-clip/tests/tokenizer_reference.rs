//! The tokenizer against ids produced by OpenAI CLIP's Python tokenizer
//! (fixture written by `fixtures/gen_tokenizer_ids.py`).

use convoi_clip::Tokenizer;
use convoi_clip::tokenizer::{CONTEXT_LENGTH, END_TOKEN, START_TOKEN};

#[derive(serde::Deserialize)]
struct Case {
    text: String,
    ids: Vec<i64>,
}

#[derive(serde::Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[test]
fn ids_equal_the_reference_tokenizer() {
    let fixture: Fixture = serde_json::from_str(include_str!("fixtures/tokenizer_ids.json"))
        .expect("fixture is valid JSON");
    assert!(fixture.cases.len() >= 15);
    let tok = Tokenizer::new().expect("built-in vocabulary");
    let mut truncated = 0;
    for case in &fixture.cases {
        let ids = tok.tokenize(&case.text);
        assert_eq!(ids, case.ids, "text {:?}", case.text);
        assert_eq!(ids.first(), Some(&START_TOKEN));
        assert_eq!(ids.last(), Some(&END_TOKEN));
        if ids.len() == CONTEXT_LENGTH {
            truncated += 1;
        }
    }
    assert!(
        truncated >= 1,
        "the fixture must include a text longer than the context"
    );
}
