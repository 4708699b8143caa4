//! README.md's shown commands and outputs, for the tests that keep them true.

use std::path::Path;

/// README.md's text.
pub fn readme() -> String {
    std::fs::read_to_string(super::repo().join("README.md")).expect("read README.md")
}

/// The fenced blocks of `markdown` (```lang … ```), each as its language and lines.
pub fn fenced_blocks(markdown: &str) -> Vec<(String, Vec<String>)> {
    let mut blocks = Vec::new();
    let mut open: Option<(String, Vec<String>)> = None;
    for line in markdown.lines() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(lang)) => open = Some((lang.trim().to_string(), Vec::new())),
            (Some(_), Some(_)) => blocks.extend(open.take()),
            (Some((_, lines)), None) => lines.push(line.to_string()),
            (None, None) => {}
        }
    }
    blocks
}

/// A shown session: each `$ command` with the output lines under it.
pub fn session(lines: &[String]) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for line in lines {
        match line.strip_prefix("$ ") {
            Some(cmd) => out.push((cmd.to_string(), Vec::new())),
            None => {
                if let Some((_, o)) = out.last_mut() {
                    o.push(line.clone());
                }
            }
        }
    }
    // The blank line between two commands is not output.
    for (_, o) in &mut out {
        while o.last().is_some_and(|l| l.is_empty()) {
            o.pop();
        }
    }
    out
}

/// The `text` blocks of README.md whose first command starts with `prefix`.
pub fn sessions_starting(prefix: &str) -> Vec<Vec<(String, Vec<String>)>> {
    fenced_blocks(&readme())
        .into_iter()
        .filter(|(lang, _)| lang == "text")
        .map(|(_, lines)| session(&lines))
        .filter(|s| s.first().is_some_and(|(cmd, _)| cmd.starts_with(prefix)))
        .collect()
}

/// `line` with every number (`-12.5`, `3267`) replaced by `#`: the shape
/// of an output line, whatever the figures of a run.
pub fn shape(line: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let minus = (c == '-' || c == '−') && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit());
        if c.is_ascii_digit() || minus {
            i += 1;
            while i < chars.len()
                && (chars[i].is_ascii_digit()
                    || (chars[i] == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())))
            {
                i += 1;
            }
            out.push('#');
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// The line of README.md's `convoi sim serve` session that starts with
/// `prefix` (`convoi sim serve: goal reached`, …).
pub fn sim_serve_line(prefix: &str) -> String {
    sessions_starting("convoi sim serve --config config/turtlebot2.toml")
        .iter()
        .flat_map(|s| s.iter().flat_map(|(_, o)| o.iter()))
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("README.md shows no line starting {prefix:?}"))
        .clone()
}

/// Writes `lines` (a file's text shown with `$ cat`) to `dir/name`.
pub fn write_shown(dir: &Path, name: &str, lines: &[String]) {
    std::fs::write(dir.join(name), lines.join("\n") + "\n").expect("write shown file");
}
