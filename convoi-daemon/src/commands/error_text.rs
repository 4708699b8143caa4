//! An error and its causes in one line, each said once.

/// The error and its chain of causes joined by ": ", leaving out a cause
/// whose text the line already ends with: a library error that spells its
/// source in its own message (`"{path}: {source}"`) and also hands it on as
/// its source would otherwise say it twice
/// ("Invalid PNG signature.: Invalid PNG signature.").
pub fn error_text(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.ends_with(text.as_str()) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read {path}: {source}")]
    struct Spelled {
        path: &'static str,
        #[source]
        source: std::io::Error,
    }

    #[test]
    fn a_cause_already_spelled_is_said_once() {
        let e = anyhow::Error::new(Spelled {
            path: "a.png",
            source: std::io::Error::other("Invalid PNG signature."),
        })
        .context("preprocess");
        assert_eq!(
            error_text(&e),
            "preprocess: cannot read a.png: Invalid PNG signature."
        );
        // A cause that is not spelled stays.
        let e = anyhow::Error::new(std::io::Error::other("disk full")).context("cannot write x");
        assert_eq!(error_text(&e), "cannot write x: disk full");
    }
}
