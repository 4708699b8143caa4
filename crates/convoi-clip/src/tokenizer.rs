//! OpenAI CLIP's `SimpleTokenizer`: byte-level BPE over the
//! `bpe_simple_vocab_16e6.txt.gz` merges, start/end tokens, context length 77.

use crate::error::ClipError;
use crate::text_clean;
use regex::Regex;
use std::collections::HashMap;
use std::io::Read;

/// The vocabulary file, compressed as OpenAI ships it (MIT, see `assets/LICENSE`).
const VOCAB_GZ: &[u8] = include_bytes!("../assets/bpe_simple_vocab_16e6.txt.gz");

/// Id of `<|startoftext|>`.
pub const START_TOKEN: i64 = 49406;
/// Id of `<|endoftext|>`.
pub const END_TOKEN: i64 = 49407;
/// CLIP's text context length.
pub const CONTEXT_LENGTH: usize = 77;
/// How many merges of the file CLIP uses (`49152 - 256 - 2`).
const MERGE_COUNT: usize = 49152 - 256 - 2;

/// CLIP's regex: special tokens, English contractions, letter runs, single digits, other symbol runs.
const PATTERN: &str = r"(?i)<\|startoftext\|>|<\|endoftext\|>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|[^\s\p{L}\p{N}]+";

/// The tokenizer: encoder table, merge ranks, byte encoder and the split regex.
#[derive(Debug)]
pub struct Tokenizer {
    encoder: HashMap<String, i64>,
    ranks: HashMap<(String, String), usize>,
    byte_encoder: [char; 256],
    pattern: Regex,
}

/// GPT-2's reversible map from bytes to printable characters.
pub fn bytes_to_unicode() -> [char; 256] {
    let mut table = ['\0'; 256];
    let printable = |b: u32| {
        (0x21..=0x7e).contains(&b) || (0xa1..=0xac).contains(&b) || (0xae..=0xff).contains(&b)
    };
    let mut n = 0;
    for b in 0..256u32 {
        let c = if printable(b) {
            b
        } else {
            n += 1;
            255 + n
        };
        table[b as usize] = char::from_u32(c).unwrap_or('\u{fffd}');
    }
    table
}

/// The order in which `bytes_to_unicode` lists its bytes (printable ones first), which fixes the first 256 ids.
fn byte_order() -> Vec<u8> {
    let printable = |b: u8| (0x21..=0x7e).contains(&b) || (0xa1..=0xac).contains(&b) || b >= 0xae;
    let mut order: Vec<u8> = (0..=255u8).filter(|&b| printable(b)).collect();
    order.extend((0..=255u8).filter(|&b| !printable(b)));
    order
}

impl Tokenizer {
    /// The tokenizer with CLIP's built-in vocabulary.
    pub fn new() -> Result<Self, ClipError> {
        let mut text = String::new();
        flate2::read::GzDecoder::new(VOCAB_GZ)
            .read_to_string(&mut text)
            .map_err(|e| {
                ClipError::Vocabulary(format!("cannot decompress the BPE vocabulary: {e}"))
            })?;
        Self::from_merges(&text)
    }

    /// A tokenizer from the text of a `bpe_simple_vocab_16e6.txt`-format file (a header line, then merges).
    pub fn from_merges(text: &str) -> Result<Self, ClipError> {
        let lines: Vec<&str> = text.split('\n').skip(1).take(MERGE_COUNT).collect();
        if lines.len() != MERGE_COUNT {
            return Err(ClipError::Vocabulary(format!(
                "expected {MERGE_COUNT} merges, found {}",
                lines.len()
            )));
        }
        let byte_encoder = bytes_to_unicode();
        let mut vocab: Vec<String> = byte_order()
            .iter()
            .map(|&b| byte_encoder[b as usize].to_string())
            .collect();
        let singles = vocab.clone();
        vocab.extend(singles.iter().map(|s| format!("{s}</w>")));
        let mut ranks = HashMap::with_capacity(MERGE_COUNT);
        for (rank, line) in lines.iter().enumerate() {
            let mut parts = line.split_whitespace();
            let (Some(a), Some(b), None) = (parts.next(), parts.next(), parts.next()) else {
                return Err(ClipError::Vocabulary(format!(
                    "merge line {} is not two symbols: {line:?}",
                    rank + 2
                )));
            };
            vocab.push(format!("{a}{b}"));
            ranks.insert((a.to_string(), b.to_string()), rank);
        }
        vocab.push("<|startoftext|>".into());
        vocab.push("<|endoftext|>".into());
        let encoder = vocab
            .into_iter()
            .enumerate()
            .map(|(i, s)| (s, i as i64))
            .collect();
        let pattern =
            Regex::new(PATTERN).map_err(|e| ClipError::Vocabulary(format!("regex: {e}")))?;
        Ok(Self {
            encoder,
            ranks,
            byte_encoder,
            pattern,
        })
    }

    /// BPE of one pre-token (already byte-encoded), as the symbols of the final word.
    fn bpe(&self, token: &str) -> Vec<String> {
        if token == "<|startoftext|>" || token == "<|endoftext|>" {
            return vec![token.to_string()];
        }
        let chars: Vec<char> = token.chars().collect();
        let Some((last, init)) = chars.split_last() else {
            return Vec::new();
        };
        let mut word: Vec<String> = init.iter().map(|c| c.to_string()).collect();
        word.push(format!("{last}</w>"));
        while word.len() > 1 {
            let best = word
                .windows(2)
                .filter_map(|p| {
                    self.ranks
                        .get(&(p[0].clone(), p[1].clone()))
                        .map(|&r| (r, p))
                })
                .min_by_key(|(r, _)| *r);
            let Some((_, pair)) = best else { break };
            let (first, second) = (pair[0].clone(), pair[1].clone());
            let mut merged = Vec::with_capacity(word.len());
            let mut i = 0;
            while i < word.len() {
                if i + 1 < word.len() && word[i] == first && word[i + 1] == second {
                    merged.push(format!("{first}{second}"));
                    i += 2;
                } else {
                    merged.push(word[i].clone());
                    i += 1;
                }
            }
            word = merged;
        }
        word
    }

    /// CLIP's `encode`: the BPE ids of the cleaned text, without start/end tokens.
    pub fn encode(&self, text: &str) -> Vec<i64> {
        let cleaned = text_clean::clean(text);
        let mut ids = Vec::new();
        for m in self.pattern.find_iter(&cleaned) {
            let encoded: String = m
                .as_str()
                .bytes()
                .map(|b| self.byte_encoder[b as usize])
                .collect();
            for symbol in self.bpe(&encoded) {
                // Every symbol of a finished BPE word is in the vocabulary by construction.
                if let Some(&id) = self.encoder.get(&symbol) {
                    ids.push(id);
                }
            }
        }
        ids
    }

    /// Start token, ids, end token; longer than [`CONTEXT_LENGTH`] is truncated keeping the end token
    /// (CLIP's `tokenize(..., truncate=True)`), no padding.
    pub fn tokenize(&self, text: &str) -> Vec<i64> {
        let mut ids = Vec::with_capacity(CONTEXT_LENGTH);
        ids.push(START_TOKEN);
        ids.extend(self.encode(text));
        ids.push(END_TOKEN);
        if ids.len() > CONTEXT_LENGTH {
            ids.truncate(CONTEXT_LENGTH);
            ids[CONTEXT_LENGTH - 1] = END_TOKEN;
        }
        ids
    }

    /// [`Tokenizer::tokenize`] padded with zeros to [`CONTEXT_LENGTH`], with the attention mask (1 on tokens).
    pub fn tokenize_padded(&self, text: &str) -> ([i64; CONTEXT_LENGTH], [i64; CONTEXT_LENGTH]) {
        let ids = self.tokenize(text);
        let mut padded = [0i64; CONTEXT_LENGTH];
        let mut mask = [0i64; CONTEXT_LENGTH];
        for (i, id) in ids.iter().enumerate() {
            padded[i] = *id;
            mask[i] = 1;
        }
        (padded, mask)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_ids_and_simple_words() {
        let t = Tokenizer::new().expect("built-in vocabulary");
        assert_eq!(t.encoder["<|startoftext|>"], START_TOKEN);
        assert_eq!(t.encoder["<|endoftext|>"], END_TOKEN);
        assert_eq!(t.tokenize(""), vec![START_TOKEN, END_TOKEN]);
    }
}
