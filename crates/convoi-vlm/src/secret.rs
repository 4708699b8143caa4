//! The API key: where it comes from and how it stays out of logs.
//!
//! The key is read from the environment variable named by `api_key_env` or
//! from the systemd credential named by `api_key_credential`
//! (`LoadCredential=NAME:/path` puts it at `$CREDENTIALS_DIRECTORY/NAME`).
//! It is held in a [`SecretString`], whose `Debug` and `Display` print
//! `[redacted]`, and no error of this crate contains it.

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;

use convoi_core::config::VlmProviderEntry;

use crate::error::SetupError;

/// The environment variable systemd sets to the directory of a unit's credentials.
pub const CREDENTIALS_DIRECTORY: &str = "CREDENTIALS_DIRECTORY";

/// Longest credential file read, bytes (an API key is well under 1 KiB).
const MAX_CREDENTIAL_BYTES: u64 = 64 * 1024;

/// A secret string (an API key). `Debug` and `Display` never show it; only
/// [`SecretString::expose`] does, for the one place that sends it.
#[derive(Clone, PartialEq, Eq)]
pub struct SecretString(String);

impl SecretString {
    /// Wraps a secret.
    pub fn new(secret: impl Into<String>) -> Self {
        Self(secret.into())
    }

    /// The secret itself: only for putting it into a request header.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// `text` with every occurrence of the secret replaced by `[redacted]`,
    /// for text that came from outside (an HTTP error body may echo the key).
    pub fn redact_in(&self, text: &str) -> String {
        if self.0.is_empty() {
            text.to_string()
        } else {
            text.replace(&self.0, "[redacted]")
        }
    }
}

impl fmt::Debug for SecretString {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SecretString([redacted])")
    }
}

impl fmt::Display for SecretString {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("[redacted]")
    }
}

/// Reads the API key of provider `index` from where its config entry says,
/// looking variables up with `env` (pass `|n| std::env::var_os(n)` for the
/// process environment).
///
/// The credential (if named) is tried first, then the environment variable
/// (if named). `Ok(None)`: the entry names no key source (a local server
/// without authentication). A named source that yields nothing is an error
/// naming the source, never the value.
pub fn load_api_key(
    entry: &VlmProviderEntry,
    index: usize,
    env: &dyn Fn(&str) -> Option<OsString>,
) -> Result<Option<SecretString>, SetupError> {
    let key_of = |field: &str| format!("vlm.provider[{index}].{field}");
    let mut tried = Vec::new();
    if let Some(name) = &entry.api_key_credential {
        match env(CREDENTIALS_DIRECTORY) {
            Some(dir) if !dir.is_empty() => {
                let path = PathBuf::from(dir).join(name);
                match read_credential(&path, &key_of("api_key_credential"))? {
                    Some(secret) => return check_secret(secret, &key_of("api_key_credential")),
                    None => tried.push(format!(
                        "credential file {} does not exist",
                        path.display()
                    )),
                }
            }
            _ => tried.push(format!(
                "${CREDENTIALS_DIRECTORY} is not set (the service needs LoadCredential={name}:/path/to/key)"
            )),
        }
    }
    if let Some(var) = &entry.api_key_env {
        match env(var) {
            Some(value) => {
                let value = value.into_string().map_err(|_| SetupError::BadKey {
                    key: key_of("api_key_env"),
                    problem: format!("environment variable {var} is not valid UTF-8"),
                })?;
                return check_secret(SecretString::new(value), &key_of("api_key_env"));
            }
            None => tried.push(format!("environment variable {var} is not set")),
        }
    }
    if tried.is_empty() {
        Ok(None)
    } else {
        Err(SetupError::KeyNotFound {
            provider: format!("vlm.provider[{index}]"),
            tried: tried.join("; "),
        })
    }
}

/// The credential at `path`, `None` if it does not exist.
fn read_credential(path: &std::path::Path, key: &str) -> Result<Option<SecretString>, SetupError> {
    let io_err = |e: std::io::Error| SetupError::BadKey {
        key: key.to_string(),
        problem: format!("cannot read credential file {}: {e}", path.display()),
    };
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_err(e)),
    };
    if meta.len() > MAX_CREDENTIAL_BYTES {
        return Err(SetupError::BadKey {
            key: key.to_string(),
            problem: format!(
                "credential file {} is {} bytes: an API key is at most {MAX_CREDENTIAL_BYTES}",
                path.display(),
                meta.len()
            ),
        });
    }
    let bytes = std::fs::read(path).map_err(io_err)?;
    let text = String::from_utf8(bytes).map_err(|_| SetupError::BadKey {
        key: key.to_string(),
        problem: format!("credential file {} is not valid UTF-8", path.display()),
    })?;
    Ok(Some(SecretString::new(text)))
}

/// Trims the trailing newline a file or `echo` adds, and checks the key can
/// go into an HTTP header. Problems never quote the key.
fn check_secret(secret: SecretString, key: &str) -> Result<Option<SecretString>, SetupError> {
    let trimmed = secret.expose().trim();
    if trimmed.is_empty() {
        return Err(SetupError::BadKey {
            key: key.to_string(),
            problem: "the API key is empty".into(),
        });
    }
    if !trimmed.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(SetupError::BadKey {
            key: key.to_string(),
            problem: "the API key contains whitespace, control or non-ASCII characters, \
                      which cannot go into an HTTP header"
                .into(),
        });
    }
    Ok(Some(SecretString::new(trimmed)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "sk-test-0123456789abcdef";

    #[test]
    fn debug_and_display_are_redacted() {
        let s = SecretString::new(KEY);
        assert!(!format!("{s:?}").contains(KEY));
        assert!(!format!("{s}").contains(KEY));
        assert!(!format!("{:?}", Some(&s)).contains(KEY));
        assert_eq!(s.expose(), KEY);
        assert_eq!(
            s.redact_in(&format!("bad key {KEY}!")),
            "bad key [redacted]!"
        );
    }

    fn entry(env: Option<&str>, cred: Option<&str>) -> VlmProviderEntry {
        VlmProviderEntry {
            model: "m".into(),
            api_key_env: env.map(Into::into),
            api_key_credential: cred.map(Into::into),
            ..Default::default()
        }
    }

    #[test]
    fn env_var_is_read_and_trimmed() {
        let env = |n: &str| (n == "MY_KEY").then(|| OsString::from(format!("{KEY}\n")));
        let k = load_api_key(&entry(Some("MY_KEY"), None), 0, &env)
            .unwrap()
            .unwrap();
        assert_eq!(k.expose(), KEY);
    }

    #[test]
    fn no_source_means_no_key() {
        assert!(
            load_api_key(&entry(None, None), 0, &|_| None)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn missing_sources_are_named_not_valued() {
        let err = load_api_key(&entry(Some("MY_KEY"), Some("vlm-key")), 2, &|_| None).unwrap_err();
        let s = err.to_string();
        assert!(s.contains("vlm.provider[2]"), "{s}");
        assert!(s.contains("MY_KEY is not set"), "{s}");
        assert!(s.contains("CREDENTIALS_DIRECTORY"), "{s}");
    }

    #[test]
    fn credential_file_wins_over_env() {
        let dir = std::env::temp_dir().join(format!("convoi-vlm-cred-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("vlm-key"), format!("{KEY}\r\n")).unwrap();
        let d = dir.clone();
        let env = move |n: &str| match n {
            CREDENTIALS_DIRECTORY => Some(d.clone().into_os_string()),
            "MY_KEY" => Some(OsString::from("from-env")),
            _ => None,
        };
        let k = load_api_key(&entry(Some("MY_KEY"), Some("vlm-key")), 0, &env)
            .unwrap()
            .unwrap();
        assert_eq!(k.expose(), KEY);
        // A missing credential falls back to the variable.
        let k = load_api_key(&entry(Some("MY_KEY"), Some("other")), 0, &env)
            .unwrap()
            .unwrap();
        assert_eq!(k.expose(), "from-env");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_keys_are_rejected_without_quoting_them() {
        let env = |_: &str| Some(OsString::from("sk-has space-secret"));
        let err = load_api_key(&entry(Some("K"), None), 0, &env).unwrap_err();
        let s = format!("{err} {err:?}");
        assert!(!s.contains("sk-has"), "{s}");
        assert!(s.contains("whitespace"), "{s}");
        let env = |_: &str| Some(OsString::from("  \n"));
        assert!(
            load_api_key(&entry(Some("K"), None), 0, &env)
                .unwrap_err()
                .to_string()
                .contains("empty")
        );
    }
}
