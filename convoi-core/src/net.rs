//! Pure helpers for the crates that talk over the network (the VLM client,
//! the model downloader): whether a URL points at this machine, and an error
//! with its sources on one line.

/// Whether `url`'s host is this machine (`localhost`, 127.0.0.0/8, `[::1]`);
/// such a server is never behind the site's proxy.
pub fn is_loopback_url(url: &str) -> bool {
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let authority = rest.split('/').next().unwrap_or_default();
    let host = if let Some(v6) = authority.strip_prefix('[') {
        v6.split(']').next().unwrap_or_default()
    } else {
        authority.split(':').next().unwrap_or_default()
    };
    host.eq_ignore_ascii_case("localhost")
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// `e` and its sources, `a: b: c`, leaving out a source whose text the line
/// already holds (HTTP clients often repeat it).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let more = s.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = s.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts() {
        assert!(is_loopback_url("http://127.0.0.1:8000/v1"));
        assert!(is_loopback_url("http://127.0.0.1:8080/x"));
        assert!(is_loopback_url("http://localhost:11434/v1"));
        assert!(is_loopback_url("http://localhost/x"));
        assert!(is_loopback_url("http://[::1]:8080"));
        assert!(!is_loopback_url("https://api.openai.com/v1"));
        assert!(!is_loopback_url("https://huggingface.co/x"));
        assert!(!is_loopback_url("http://192.0.2.5:8000/v1")); // TEST-NET-1, never contacted
        assert!(!is_loopback_url("http://127.example.com/x"));
    }

    #[derive(Debug)]
    struct E(&'static str, Option<Box<E>>);
    impl std::fmt::Display for E {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(self.0)
        }
    }
    impl std::error::Error for E {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            self.1.as_deref().map(|e| e as _)
        }
    }

    #[test]
    fn chain_joins_sources_without_repeats() {
        let e = E(
            "request failed: timed out",
            Some(Box::new(E(
                "timed out",
                Some(Box::new(E("os error 110", None))),
            ))),
        );
        assert_eq!(error_chain(&e), "request failed: timed out: os error 110");
    }
}
