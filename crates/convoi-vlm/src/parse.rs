//! From the model's answer text to the ordered marker list M_ref.
//!
//! Models answer in many shapes: a JSON list, a list inside an object or a
//! code fence, prose ("I'd go 3, then 7 and 8"), ranges ("2-5", "2 to 5",
//! "2..5"), repeats ("[1, 2, 1, 2]"). [`parse_answer`] reads, in this order of
//! preference:
//!
//! 1. the text after the last `</think>` if there is one (reasoning models);
//! 2. the last `[...]` list without letters that holds a number;
//! 3. else the last code fence that holds a number;
//! 4. else the whole text.
//!
//! Numbers glued to letters ("3rd", "gpt4", "2D") and decimals ("2.5 m") are
//! not markers and are skipped; `3.0` counts as 3. A range whose ends are both
//! on the image is expanded (descending if written so); otherwise its two ends
//! are read as single numbers. Each marker is kept once, at its first mention;
//! numbers not on the image (outside 1..=N) are dropped and reported.
//!
//! The function is total: any input gives a value or an error, in time linear
//! in the input (times N for ranges), and never panics.

use thiserror::Error;

/// Most markers an image may carry for parsing (the config allows 10 × 20).
pub const MAX_MARKERS: u32 = 1000;

/// The markers read from an answer.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ParsedAnswer {
    /// M_ref: the marker numbers in order, each once, all in 1..=N.
    pub numbers: Vec<u32>,
    /// Numbers in the answer that are not on the image (outside 1..=N), each
    /// once, in order of appearance; values beyond `i64` are clamped.
    pub dropped: Vec<i64>,
    /// Markers the answer named more than once (kept at their first mention).
    pub repeated: Vec<u32>,
}

/// Why no reference path could be read from an answer.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ParseError {
    /// The image has no markers, so no answer can name one.
    #[error("the image has no markers (N = 0)")]
    NoMarkers,
    /// More markers than [`MAX_MARKERS`].
    #[error("{0} markers: at most {MAX_MARKERS} supported")]
    TooManyMarkers(u32),
    /// Nothing but whitespace.
    #[error("the answer is empty")]
    Empty,
    /// Text without any number in it.
    #[error("the answer names no marker number")]
    NoNumbers,
    /// Numbers, but none of them on the image.
    #[error("no number in the answer is a marker on the image (1 to {markers}): got {}", list(.dropped))]
    NoneValid {
        /// The numbers found, all out of range.
        dropped: Vec<i64>,
        /// N.
        markers: u32,
    },
}

fn list(values: &[i64]) -> String {
    let mut s: Vec<String> = values.iter().take(10).map(|v| v.to_string()).collect();
    if values.len() > 10 {
        s.push(format!("… ({} in all)", values.len()));
    }
    s.join(", ")
}

/// Reads the ordered marker list from `text` for an image with markers 1..=`markers`.
pub fn parse_answer(text: &str, markers: u32) -> Result<ParsedAnswer, ParseError> {
    if markers == 0 {
        return Err(ParseError::NoMarkers);
    }
    if markers > MAX_MARKERS {
        return Err(ParseError::TooManyMarkers(markers));
    }
    if text.trim().is_empty() {
        return Err(ParseError::Empty);
    }
    let text = match text.rfind("</think>") {
        Some(i) if !text[i + "</think>".len()..].trim().is_empty() => &text[i + "</think>".len()..],
        _ => text,
    };
    let chars: Vec<char> = text.chars().collect();
    let items = last_bracket_list(&chars)
        .or_else(|| last_fence(text))
        .unwrap_or_else(|| tokenize(&chars));
    collect(&items, markers)
}

/// One lexical item of an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Item {
    /// An integer, clamped to `i64`.
    Num(i64),
    /// A range operator between two numbers: `-`, `–`, `—`, `..`, `to`, `through`, …
    Range,
    /// Anything else that separates numbers (punctuation, words).
    Sep,
}

fn has_number(items: &[Item]) -> bool {
    items.iter().any(|i| matches!(i, Item::Num(_)))
}

/// The items of the last top-level `[...]` without letters that has a number.
fn last_bracket_list(chars: &[char]) -> Option<Vec<Item>> {
    let mut best = None;
    let mut depth = 0usize;
    let mut start = 0usize;
    for (i, &c) in chars.iter().enumerate() {
        match c {
            '[' => {
                if depth == 0 {
                    start = i + 1;
                }
                depth += 1;
            }
            ']' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    let inner = chars.get(start..i).unwrap_or_default();
                    if !inner.iter().any(|c| c.is_alphabetic()) {
                        let items = tokenize(inner);
                        if has_number(&items) {
                            best = Some(items);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    best
}

/// The items of the last ``` fence (an unclosed one runs to the end) that has a number.
fn last_fence(text: &str) -> Option<Vec<Item>> {
    let parts: Vec<&str> = text.split("```").collect();
    if parts.len() < 2 {
        return None;
    }
    parts
        .iter()
        .skip(1)
        .step_by(2)
        .filter_map(|body| {
            let body = strip_language_tag(body);
            let items = tokenize(&body.chars().collect::<Vec<_>>());
            has_number(&items).then_some(items)
        })
        .next_back()
}

/// A fence's body without its info string (```json, ```text).
fn strip_language_tag(body: &str) -> &str {
    match body.split_once('\n') {
        Some((first, rest)) => {
            let tag = first.trim();
            let is_tag = tag.chars().any(|c| c.is_ascii_alphabetic())
                && tag
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-_.".contains(c));
            if is_tag { rest } else { body }
        }
        None => body,
    }
}

fn is_dash(c: char) -> bool {
    matches!(c, '-' | '\u{2010}'..='\u{2015}' | '\u{2212}')
}

fn is_word_char(c: char) -> bool {
    c.is_alphabetic() || c == '_'
}

/// Splits text into numbers, range operators and separators.
fn tokenize(chars: &[char]) -> Vec<Item> {
    let mut items = Vec::new();
    let at = |i: usize| chars.get(i).copied();
    let mut i = 0;
    let mut negative = false;
    while let Some(c) = at(i) {
        if c.is_ascii_digit() {
            let start = i;
            let mut value: u64 = 0;
            while let Some(d) = at(i).and_then(|d| d.to_digit(10).filter(|_| d.is_ascii_digit())) {
                value = value.saturating_mul(10).saturating_add(u64::from(d));
                i += 1;
            }
            let mut integral = true;
            if at(i) == Some('.') && at(i + 1).is_some_and(|d| d.is_ascii_digit()) {
                i += 1;
                while let Some(d) = at(i).filter(|d| d.is_ascii_digit()) {
                    integral &= d == '0';
                    i += 1;
                }
            }
            let glued = start
                .checked_sub(1)
                .and_then(at)
                .is_some_and(|p| is_word_char(p) || p.is_ascii_digit())
                || at(i).is_some_and(|n| is_word_char(n) || n.is_ascii_digit());
            if glued || !integral {
                items.push(Item::Sep);
            } else {
                let v = i64::try_from(value).unwrap_or(i64::MAX);
                items.push(Item::Num(if negative { -v } else { v }));
            }
            negative = false;
            continue;
        }
        negative = false;
        if is_word_char(c) {
            let start = i;
            while at(i).is_some_and(is_word_char) {
                i += 1;
            }
            let word: String = chars
                .get(start..i)
                .unwrap_or_default()
                .iter()
                .collect::<String>()
                .to_lowercase();
            items.push(
                if matches!(word.as_str(), "to" | "through" | "thru" | "till" | "until") {
                    Item::Range
                } else {
                    Item::Sep
                },
            );
            continue;
        }
        if is_dash(c) {
            // A sign when glued to a digit and not after a number: "[-1, 3]".
            let prev = chars
                .get(..i)
                .unwrap_or_default()
                .iter()
                .rev()
                .find(|p| !p.is_whitespace());
            let sign_context = prev.is_none_or(|p| "[(,;:={".contains(*p));
            if sign_context && at(i + 1).is_some_and(|d| d.is_ascii_digit()) {
                negative = true;
            } else {
                items.push(Item::Range);
            }
            i += 1;
            continue;
        }
        if c == '.' {
            let mut j = i;
            while at(j) == Some('.') {
                j += 1;
            }
            items.push(if j - i == 2 { Item::Range } else { Item::Sep });
            i = j;
            continue;
        }
        if !c.is_whitespace() {
            items.push(Item::Sep);
        }
        i += 1;
    }
    items
}

/// How often a marker has been named so far.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Seen {
    Never,
    Once,
    Again,
}

struct Collector {
    markers: u32,
    seen: Vec<Seen>,
    out: ParsedAnswer,
    /// Markers named more than once; when all are, nothing new can be learnt from ranges.
    again: u32,
}

impl Collector {
    fn on_image(&self, v: i64) -> bool {
        v >= 1 && v <= i64::from(self.markers)
    }

    fn push(&mut self, v: i64) {
        if !self.on_image(v) {
            if !self.out.dropped.contains(&v) {
                self.out.dropped.push(v);
            }
            return;
        }
        let n = v as u32; // 1..=markers ≤ MAX_MARKERS: fits
        let Some(state) = self.seen.get_mut(n as usize) else {
            return;
        };
        match *state {
            Seen::Never => {
                *state = Seen::Once;
                self.out.numbers.push(n);
            }
            Seen::Once => {
                *state = Seen::Again;
                self.again += 1;
                self.out.repeated.push(n);
            }
            Seen::Again => {}
        }
    }

    fn push_range(&mut self, a: i64, b: i64) {
        if !(self.on_image(a) && self.on_image(b)) {
            self.push(a);
            self.push(b);
            return;
        }
        if self.again == self.markers {
            return;
        }
        if a <= b {
            (a..=b).for_each(|v| self.push(v));
        } else {
            (b..=a).rev().for_each(|v| self.push(v));
        }
    }
}

fn collect(items: &[Item], markers: u32) -> Result<ParsedAnswer, ParseError> {
    let mut c = Collector {
        markers,
        seen: vec![Seen::Never; markers as usize + 1],
        out: ParsedAnswer::default(),
        again: 0,
    };
    let mut any = false;
    let mut k = 0;
    while let Some(item) = items.get(k) {
        match (item, items.get(k + 1), items.get(k + 2)) {
            (Item::Num(a), Some(Item::Range), Some(Item::Num(b))) => {
                any = true;
                c.push_range(*a, *b);
                k += 3;
            }
            (Item::Num(a), _, _) => {
                any = true;
                c.push(*a);
                k += 1;
            }
            _ => k += 1,
        }
    }
    if !c.out.numbers.is_empty() {
        Ok(c.out)
    } else if any {
        Err(ParseError::NoneValid {
            dropped: c.out.dropped,
            markers,
        })
    } else {
        Err(ParseError::NoNumbers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nums(text: &str, n: u32) -> Vec<u32> {
        parse_answer(text, n)
            .unwrap_or_else(|e| panic!("{text:?}: {e}"))
            .numbers
    }

    #[test]
    fn json_fence_and_object() {
        assert_eq!(nums("[3, 7, 8]", 18), [3, 7, 8]);
        assert_eq!(nums("```json\n[3,7,8]\n```", 18), [3, 7, 8]);
        assert_eq!(nums("```\n3, 7, 8\n```", 18), [3, 7, 8]);
        assert_eq!(nums("{\"path\": [12, 9, 4]}", 18), [12, 9, 4]);
        assert_eq!(nums("[\"3\", \"7\"]", 18), [3, 7]);
        assert_eq!(nums("[3.0, 7.0]", 18), [3, 7]);
    }

    #[test]
    fn the_final_list_wins_over_earlier_numbers() {
        let t = "There are 18 markers; 1 to 6 are in the first row. I pick [3, 7, 8].";
        assert_eq!(nums(t, 18), [3, 7, 8]);
        let t = "Markers 1-18 are visible.\n```json\n3, 9\n```";
        assert_eq!(nums(t, 18), [3, 9]);
        let t = "<think>maybe [1, 2, 3]?</think>\n[4, 10]";
        assert_eq!(nums(t, 18), [4, 10]);
    }

    #[test]
    fn prose() {
        assert_eq!(nums("I'd go 3, then 7 and 8", 18), [3, 7, 8]);
        assert_eq!(nums("Go to 3. Then 7.", 18), [3, 7]);
        assert_eq!(
            nums("The 3rd marker is grass; take 2 (2.5 m away), then 5", 18),
            [2, 5]
        );
        assert_eq!(nums("**Answer:** 4 → 10 → 16", 18), [4, 10, 16]);
    }

    #[test]
    fn ranges() {
        assert_eq!(nums("2-5", 18), [2, 3, 4, 5]);
        assert_eq!(nums("2 to 5, then 11", 18), [2, 3, 4, 5, 11]);
        assert_eq!(nums("[5–2]", 18), [5, 4, 3, 2]);
        assert_eq!(nums("2..4", 18), [2, 3, 4]);
        // An end off the image: the ends are read as single numbers.
        let p = parse_answer("2-50", 18).unwrap();
        assert_eq!((p.numbers, p.dropped), (vec![2], vec![50]));
    }

    #[test]
    fn repeats_are_kept_once_and_reported() {
        let p = parse_answer("[1, 2, 1, 2, 2]", 18).unwrap();
        assert_eq!(p.numbers, [1, 2]);
        assert_eq!(p.repeated, [1, 2]);
    }

    #[test]
    fn out_of_range_numbers_are_dropped_and_reported() {
        let p = parse_answer("[0, 3, 19, -1, 7, 99999999999999999999999]", 18).unwrap();
        assert_eq!(p.numbers, [3, 7]);
        assert_eq!(p.dropped, [0, 19, -1, i64::MAX]);
    }

    #[test]
    fn no_valid_number_is_an_error() {
        assert_eq!(parse_answer("", 5), Err(ParseError::Empty));
        assert_eq!(parse_answer("  \n", 5), Err(ParseError::Empty));
        assert_eq!(
            parse_answer("I cannot see any markers.", 5),
            Err(ParseError::NoNumbers)
        );
        let e = parse_answer("[0, 9]", 5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no number in the answer is a marker on the image (1 to 5): got 0, 9"
        );
        assert_eq!(parse_answer("[1]", 0), Err(ParseError::NoMarkers));
        assert_eq!(
            parse_answer("[1]", MAX_MARKERS + 1),
            Err(ParseError::TooManyMarkers(MAX_MARKERS + 1))
        );
    }
}
