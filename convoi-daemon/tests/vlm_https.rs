//! `convoi vlm ask` over HTTPS to a server on 127.0.0.1 that speaks TLS
//! with Python's OpenSSL (`tests/tls/https_provider.py`), with a test CA
//! that `openssl` makes: convoi's TLS (rustls on `ring`, the system's
//! roots through `SSL_CERT_FILE`) completes a real handshake, and refuses a
//! server whose certificate it cannot verify.

mod common;

use common::http::openai_body;
use common::process::wait_exit;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const KEY: &str = "sk-convoi-https-test-5eed";
const KEY_VAR: &str = "CONVOI_TEST_VLM_KEY";

fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl")
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run openssl (Debian: apt install openssl)");
    assert!(
        out.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A scratch dir with `ca.pem` (a test CA) and `leaf.pem`/`leaf.key`, a
/// server certificate for 127.0.0.1 that the CA signed.
fn certificates(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convoi-https-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let ec = [
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:prime256v1",
        "-nodes",
    ];
    let mut ca = vec!["req", "-x509", "-days", "2", "-subj", "/CN=convoi test CA"];
    ca.extend(ec);
    ca.extend([
        "-keyout",
        "ca.key",
        "-out",
        "ca.pem",
        "-addext",
        "basicConstraints=critical,CA:TRUE",
        "-addext",
        "keyUsage=critical,keyCertSign,cRLSign",
    ]);
    openssl(&dir, &ca);
    let mut csr = vec!["req", "-subj", "/CN=127.0.0.1"];
    csr.extend(ec);
    csr.extend(["-keyout", "leaf.key", "-out", "leaf.csr"]);
    openssl(&dir, &csr);
    std::fs::write(
        dir.join("leaf.ext"),
        "subjectAltName=IP:127.0.0.1\nextendedKeyUsage=serverAuth\nbasicConstraints=CA:FALSE\n",
    )
    .expect("write leaf.ext");
    openssl(
        &dir,
        &[
            "x509",
            "-req",
            "-days",
            "2",
            "-in",
            "leaf.csr",
            "-CA",
            "ca.pem",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-extfile",
            "leaf.ext",
            "-out",
            "leaf.pem",
        ],
    );
    dir
}

/// The Python server answering `count` requests with `text`; returns it
/// and its port.
fn serve(
    dir: &Path,
    text: &str,
    count: usize,
) -> (Child, u16, BufReader<std::process::ChildStdout>) {
    std::fs::write(dir.join("body.json"), openai_body(text)).expect("write body");
    let script = common::repo().join("tests/tls/https_provider.py");
    let mut child = Command::new("python3")
        .arg(script)
        .arg(dir.join("leaf.pem"))
        .arg(dir.join("leaf.key"))
        .arg(dir.join("body.json"))
        .arg(count.to_string())
        .stdout(Stdio::piped())
        .spawn()
        .expect("run python3 tests/tls/https_provider.py");
    let mut out = BufReader::new(child.stdout.take().expect("server stdout"));
    let mut line = String::new();
    out.read_line(&mut line).expect("the server's port line");
    let port = line
        .trim()
        .strip_prefix("port ")
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("the server printed {line:?}, not its port"));
    (child, port, out)
}

/// `convoi vlm ask` against `https://127.0.0.1:PORT/v1` with `SSL_CERT_FILE`
/// set to `roots`.
fn ask(dir: &Path, port: u16, roots: &Path) -> (i32, String, String) {
    let platform = format!(
        "[contexts]\ncatalogue = {:?}\n\n[vlm]\ntimeout_s = 10.0\nmax_retries = 0\n\n\
         [[vlm.provider]]\nname = \"tls test\"\nbase_url = \"https://127.0.0.1:{port}/v1\"\n\
         model = \"gpt-4o\"\napi_key_env = \"{KEY_VAR}\"\n",
        common::repo()
            .join("config/contexts/default.toml")
            .display()
            .to_string()
    );
    std::fs::write(dir.join("robot.toml"), platform).expect("write config");
    let img = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8 * 3, y as u8 * 4, 90]));
    img.save(dir.join("marked.jpg")).expect("write JPEG");
    let out = Command::new(env!("CARGO_BIN_EXE_convoi"))
        .args(["vlm", "ask", "--config"])
        .arg(dir.join("robot.toml"))
        .arg("--image")
        .arg(dir.join("marked.jpg"))
        .args(["--markers", "18", "--context", "corridor"])
        .env(KEY_VAR, KEY)
        .env("SSL_CERT_FILE", roots)
        .env_remove("SSL_CERT_DIR")
        .env_remove("HTTPS_PROXY")
        .env_remove("https_proxy")
        .env_remove("ALL_PROXY")
        .env_remove("all_proxy")
        .output()
        .expect("run convoi");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn server_lines(mut server: Child, out: BufReader<std::process::ChildStdout>) -> Vec<String> {
    if wait_exit(&mut server, Duration::from_secs(40)).is_none() {
        let _ = server.kill();
        let _ = server.wait();
    }
    out.lines().map_while(Result::ok).collect()
}

#[test]
fn a_server_certified_by_a_trusted_ca_answers() {
    let dir = certificates("trusted");
    let (server, port, out) = serve(&dir, "Sure: [4, 9, 10]", 1);
    let (code, stdout, stderr) = ask(&dir, port, &dir.join("ca.pem"));
    let lines = server_lines(server, out);
    assert_eq!(
        code, 0,
        "stdout:\n{stdout}\nstderr:\n{stderr}\nserver: {lines:?}"
    );
    assert!(stdout.contains("numbers:  [4, 9, 10]"), "{stdout}");
    assert!(
        stdout.contains("provider: tls test (1 request)"),
        "{stdout}"
    );
    assert_eq!(lines, ["request /v1/chat/completions"], "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_server_whose_certificate_no_trusted_ca_signed_is_refused() {
    let dir = certificates("untrusted");
    // The roots are another CA's: the server's chain leads to none of them.
    let other = certificates("other-ca");
    let (server, port, out) = serve(&dir, "Sure: [4, 9, 10]", 1);
    let (code, stdout, stderr) = ask(&dir, port, &other.join("ca.pem"));
    let lines = server_lines(server, out);
    assert_eq!(code, 1, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(!stdout.contains("numbers:"), "{stdout}");
    assert!(
        stderr.to_lowercase().contains("certificate"),
        "the error does not name the certificate:\n{stderr}"
    );
    assert!(
        !lines.iter().any(|l| l.starts_with("request")),
        "the server got a request over a refused handshake: {lines:?}"
    );
    assert!(!stderr.contains(KEY) && !stdout.contains(KEY));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&other);
}
