//! CLIP's text cleaning: `basic_clean` (ftfy + HTML unescape twice + strip) and
//! `whitespace_clean` (collapse runs of whitespace), then lower case.
//!
//! ftfy is approximated by the fixes of its default configuration that apply
//! to ordinary, correctly decoded text: terminal escapes and control
//! characters removed, line breaks unified, Latin ligatures and full-width
//! characters replaced, curly quotes straightened, NFC normalisation. Its
//! mojibake repair (text decoded with the wrong codec) is not reproduced.

use unicode_normalization::UnicodeNormalization;

/// The text CLIP's tokenizer splits: `whitespace_clean(basic_clean(text)).lower()`.
pub fn clean(text: &str) -> String {
    let fixed = fix_text(text);
    let unescaped = html_unescape(&html_unescape(&fixed));
    whitespace_clean(unescaped.trim()).to_lowercase()
}

/// Collapse every run of Unicode whitespace into one space and trim.
pub fn whitespace_clean(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The ftfy fixes described in the module documentation.
pub fn fix_text(text: &str) -> String {
    let text = remove_terminal_escapes(text);
    let text = text.replace("\r\n", "\n");
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\r' | '\u{2028}' | '\u{2029}' | '\u{85}' => out.push('\n'),
            '\u{2018}' | '\u{2019}' | '\u{201a}' | '\u{201b}' => out.push('\''),
            '\u{201c}' | '\u{201d}' | '\u{201e}' | '\u{201f}' => out.push('"'),
            '\u{fb00}' => out.push_str("ff"),
            '\u{fb01}' => out.push_str("fi"),
            '\u{fb02}' => out.push_str("fl"),
            '\u{fb03}' => out.push_str("ffi"),
            '\u{fb04}' => out.push_str("ffl"),
            '\u{fb05}' | '\u{fb06}' => out.push_str("st"),
            '\u{0132}' => out.push_str("IJ"),
            '\u{0133}' => out.push_str("ij"),
            '\u{3000}' => out.push(' '),
            '\u{ff01}'..='\u{ff5e}' => {
                // Full-width ASCII → ASCII (ftfy's fix_character_width).
                out.push(char::from_u32(c as u32 - 0xfee0).unwrap_or(c))
            }
            c if is_removed_control(c) => {}
            c => out.push(c),
        }
    }
    out.nfc().collect()
}

/// ftfy's `remove_control_chars`: C0 controls except tab/newline/form feed/CR,
/// DEL, C1 controls, and a few invisible format characters.
fn is_removed_control(c: char) -> bool {
    matches!(c,
        '\u{00}'..='\u{08}' | '\u{0b}' | '\u{0e}'..='\u{1f}' | '\u{7f}' | '\u{80}'..='\u{84}' | '\u{86}'..='\u{9f}'
        | '\u{206a}'..='\u{206f}' | '\u{feff}' | '\u{fff9}'..='\u{fffc}'
        | '\u{1d173}'..='\u{1d17a}' | '\u{e0000}'..='\u{e007f}')
}

/// Remove ANSI terminal escape sequences (`ESC [ … letter`).
fn remove_terminal_escapes(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' && chars.peek() == Some(&'[') {
            chars.next();
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Named character references recognised by [`html_unescape`] (the common
/// ones; Python's `html.unescape` knows all of HTML5's).
const NAMED: &[(&str, &str)] = &[
    ("amp", "&"),
    ("lt", "<"),
    ("gt", ">"),
    ("quot", "\""),
    ("apos", "'"),
    ("nbsp", "\u{a0}"),
    ("copy", "©"),
    ("reg", "®"),
    ("trade", "™"),
    ("hellip", "…"),
    ("mdash", "—"),
    ("ndash", "–"),
    ("lsquo", "‘"),
    ("rsquo", "’"),
    ("ldquo", "“"),
    ("rdquo", "”"),
    ("laquo", "«"),
    ("raquo", "»"),
    ("deg", "°"),
    ("euro", "€"),
    ("pound", "£"),
    ("yen", "¥"),
    ("cent", "¢"),
    ("sect", "§"),
    ("middot", "·"),
    ("bull", "•"),
    ("times", "×"),
    ("divide", "÷"),
    ("eacute", "é"),
    ("egrave", "è"),
    ("agrave", "à"),
    ("aacute", "á"),
    ("uuml", "ü"),
    ("ouml", "ö"),
    ("auml", "ä"),
    ("szlig", "ß"),
    ("ccedil", "ç"),
    ("ntilde", "ñ"),
];

/// Python's `html.unescape` for numeric references (`&#NN;`, `&#xHH;`) and the
/// named references in [`NAMED`] (with or without the trailing `;` for the
/// first five, like HTML5).
pub fn html_unescape(text: &str) -> String {
    if !text.contains('&') {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(pos) = rest.find('&') {
        out.push_str(&rest[..pos]);
        let after = &rest[pos + 1..];
        match unescape_one(after) {
            Some((s, used)) => {
                out.push_str(&s);
                rest = &after[used..];
            }
            None => {
                out.push('&');
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// One reference after its `&`: the replacement and the bytes consumed.
fn unescape_one(after: &str) -> Option<(String, usize)> {
    if let Some(num) = after.strip_prefix('#') {
        let (hex, digits) = match num.strip_prefix(['x', 'X']) {
            Some(h) => (true, h),
            None => (false, num),
        };
        let len = digits
            .find(|c: char| {
                if hex {
                    !c.is_ascii_hexdigit()
                } else {
                    !c.is_ascii_digit()
                }
            })
            .unwrap_or(digits.len());
        if len == 0 {
            return None;
        }
        let value =
            u32::from_str_radix(&digits[..len], if hex { 16 } else { 10 }).unwrap_or(u32::MAX);
        let mut used = 1 + usize::from(hex) + len;
        if digits[len..].starts_with(';') {
            used += 1;
        }
        let c = match value {
            0x80..=0x9f => cp1252(value),
            0 | 0xd800..=0xdfff => Some('\u{fffd}'),
            v if v > 0x10ffff => Some('\u{fffd}'),
            v => char::from_u32(v),
        }?;
        return Some((c.to_string(), used));
    }
    for (name, value) in NAMED {
        if let Some(tail) = after.strip_prefix(name) {
            if tail.starts_with(';') {
                return Some((value.to_string(), name.len() + 1));
            }
            if matches!(
                *name,
                "amp" | "lt" | "gt" | "quot" | "nbsp" | "copy" | "reg"
            ) {
                return Some((value.to_string(), name.len()));
            }
        }
    }
    None
}

/// The Windows-1252 characters that HTML maps numeric references 0x80–0x9f to.
fn cp1252(v: u32) -> Option<char> {
    const TABLE: [char; 32] = [
        '€', '\u{81}', '‚', 'ƒ', '„', '…', '†', '‡', 'ˆ', '‰', 'Š', '‹', 'Œ', '\u{8d}', 'Ž',
        '\u{8f}', '\u{90}', '‘', '’', '“', '”', '•', '–', '—', '˜', '™', 'š', '›', 'œ', '\u{9d}',
        'ž', 'Ÿ',
    ];
    TABLE.get((v - 0x80) as usize).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cleans_like_clip() {
        assert_eq!(clean("  Hello\n\tWORLD  "), "hello world");
        assert_eq!(clean("fish &amp;amp; chips"), "fish & chips");
        assert_eq!(clean("&#x41;&#66;"), "ab");
        assert_eq!(clean("\u{201c}quoted\u{201d}"), "\"quoted\"");
        assert_eq!(clean("e\u{301}"), "\u{e9}");
        assert_eq!(clean("Ｈｉ"), "hi");
    }
}
