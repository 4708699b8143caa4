//! Strings from outside (a DDS peer, a recording, a file) quoted in errors,
//! logs and status, cut to a bound: a 200 KB `frame_id` must not become a
//! 200 KB log line, nor be kept whole in every error that names it.

use std::borrow::Cow;

/// Most characters of an outside string quoted in an error, log line or status.
pub const MAX_QUOTED_CHARS: usize = 200;

/// `text` as it may be quoted: whole when it has at most
/// [`MAX_QUOTED_CHARS`] characters, else its first [`MAX_QUOTED_CHARS`]
/// characters and `… (N bytes in all)`. Cuts at a character boundary.
pub fn cut(text: &str) -> Cow<'_, str> {
    cut_to(text, MAX_QUOTED_CHARS)
}

/// [`cut`] with a bound of `max_chars` characters.
pub fn cut_to(text: &str, max_chars: usize) -> Cow<'_, str> {
    match text.char_indices().nth(max_chars) {
        None => Cow::Borrowed(text),
        Some((end, _)) => Cow::Owned(format!("{}… ({} bytes in all)", &text[..end], text.len())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_strings_stay_and_long_ones_are_cut_with_their_length() {
        assert_eq!(cut("laser"), "laser");
        assert!(matches!(cut("laser"), Cow::Borrowed(_)));
        let exactly = "x".repeat(MAX_QUOTED_CHARS);
        assert_eq!(cut(&exactly), exactly.as_str());
        let long = "f".repeat(200_000);
        let c = cut(&long);
        assert_eq!(c, format!("{}… (200000 bytes in all)", "f".repeat(200)));
        assert!(c.len() < 230, "{}", c.len());
    }

    #[test]
    fn cuts_fall_between_characters() {
        // Three-byte and four-byte characters: byte 200 is inside one.
        let wide = "é€𝄞".repeat(100);
        let c = cut(&wide);
        assert!(c.starts_with("é€𝄞"));
        assert_eq!(
            c.chars().take_while(|&ch| ch != '…').count(),
            MAX_QUOTED_CHARS
        );
        assert!(
            c.ends_with(&format!("({} bytes in all)", wide.len())),
            "{c}"
        );
        assert_eq!(cut_to("abc", 0), "… (3 bytes in all)");
        assert_eq!(cut_to("", 0), "");
    }
}
