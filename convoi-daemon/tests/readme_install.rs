//! README.md's "Install on a robot" block, run up to its `check-config`
//! line in a scratch root: the config it deploys must run CoNVOI with the
//! models it fetched (`check-config --strict` passes and names the mode).
//!
//! What stands in for what, and only that: the paths are taken under the
//! scratch root; `sudo`, `runuser -u convoi --` and `useradd` are left out
//! (no root here); `cargo build` is the test's own build (a copy of it
//! stands in for `target/release/convoi`, so the `objcopy` lines split and
//! strip it as they would the release binary); the model
//! download gets `--manifest` naming the generated tiny CLIP test models,
//! served on 127.0.0.1 (no model hub here); and the `pip install` of the
//! ONNX Runtime wheel is the test environment's venv of that same wheel.
//! Every line is otherwise run as written, by bash, and each stand-in must
//! find what it replaces (a changed README fails the test).

mod common;

use common::readme::{fenced_blocks, readme};
use common::{clip_test_models, test_env_path};
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The absolute paths the block installs to, all taken under the scratch root.
const SYSTEM_PATHS: [&str; 6] = [
    "/etc/convoi",
    "/var/lib/convoi",
    "/opt/onnxruntime",
    "/usr/local/bin",
    "/usr/lib/debug",
    "/tmp/ort",
];

/// The install block's commands, continuation lines joined, up to and with
/// the `check-config` line.
fn install_lines() -> Vec<String> {
    let text = readme();
    let section = text
        .split("## Install on a robot")
        .nth(1)
        .expect("README.md has an \"Install on a robot\" section");
    let (_, lines) = fenced_blocks(section)
        .into_iter()
        .find(|(lang, _)| lang == "sh")
        .expect("an sh block in the install section");
    let mut joined: Vec<String> = Vec::new();
    let mut cont = false;
    for line in lines {
        let (body, more) = match line.strip_suffix('\\') {
            Some(b) => (b.to_string(), true),
            None => (line.clone(), false),
        };
        match (cont, joined.last_mut()) {
            (true, Some(last)) => last.push_str(body.trim_start()),
            _ => joined.push(body),
        }
        cont = more;
    }
    let end = joined
        .iter()
        .position(|l| l.contains("convoi check-config"))
        .expect("the install block runs check-config");
    joined.truncate(end + 1);
    joined
}

/// `line` with each of [`SYSTEM_PATHS`] that starts a path moved under `root`.
fn under_root(line: &str, root: &Path) -> String {
    let root = root.display().to_string();
    let mut out = String::new();
    let mut rest = line;
    'outer: while !rest.is_empty() {
        let starts_path = out
            .chars()
            .last()
            .is_none_or(|c| c.is_whitespace() || c == '"' || c == '\'' || c == '=');
        if starts_path {
            for p in SYSTEM_PATHS {
                if let Some(after) = rest.strip_prefix(p) {
                    out.push_str(&root);
                    out.push_str(p);
                    rest = after;
                    continue 'outer;
                }
            }
        }
        let c = rest.chars().next().unwrap_or_default();
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// Serves `files` (URL path → bytes) on 127.0.0.1 to at most 8 requests
/// within 60 s; returns the base URL.
fn serve(files: Vec<(String, Vec<u8>)>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1");
    let url = format!("http://{}", listener.local_addr().expect("addr"));
    listener.set_nonblocking(true).expect("nonblocking");
    std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut served = 0;
        while served < 8 && Instant::now() < deadline {
            let Ok((mut sock, _)) = listener.accept() else {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            };
            served += 1;
            let _ = sock.set_nonblocking(false);
            let _ = sock.set_read_timeout(Some(Duration::from_secs(10)));
            let _ = sock.set_write_timeout(Some(Duration::from_secs(10)));
            let mut head = Vec::new();
            let mut byte = [0u8; 1];
            while !head.ends_with(b"\r\n\r\n") && head.len() < 16 * 1024 {
                match sock.read(&mut byte) {
                    Ok(1) => head.push(byte[0]),
                    _ => break,
                }
            }
            let head = String::from_utf8_lossy(&head).into_owned();
            let target = head.split_whitespace().nth(1).unwrap_or_default();
            match files.iter().find(|(path, _)| path == target) {
                Some((_, body)) => {
                    let _ = write!(
                        sock,
                        "HTTP/1.1 200 OK\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                        body.len()
                    );
                    let _ = sock.write_all(body);
                }
                None => {
                    let _ = write!(
                        sock,
                        "HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
                    );
                }
            }
        }
    });
    url
}

/// The venv an `onnxruntime` wheel's library lies in
/// (`VENV/lib/python3.X/site-packages/onnxruntime/capi/LIB`).
fn venv_of(lib: &Path) -> PathBuf {
    lib.ancestors()
        .nth(6)
        .unwrap_or_else(|| panic!("{} is not inside a venv", lib.display()))
        .to_path_buf()
}

#[test]
fn the_install_block_deploys_a_config_that_runs_convoi() {
    let (Some(models), Some(ort)) = (clip_test_models(), test_env_path("ORT_DYLIB_PATH")) else {
        return;
    };
    let readme_ort = "libonnxruntime.so.1.22.1";
    assert_eq!(
        ort.file_name().and_then(|n| n.to_str()),
        Some(readme_ort),
        "README installs ONNX Runtime 1.22.1; the test environment has {}",
        ort.display()
    );
    let root = std::env::temp_dir().join(format!("convoi-install-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    for d in [
        "etc",
        "var/lib",
        "opt",
        "usr/local/bin",
        "usr/lib",
        "tmp",
        "build",
    ] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    // The build the block installs: this test's binary, copied.
    let built = root.join("build/convoi");
    std::fs::copy(env!("CARGO_BIN_EXE_convoi"), &built).expect("copy the convoi binary");
    // The tiny test models, under the names the block fetches.
    let mut files = Vec::new();
    let mut manifest = String::new();
    for (name, role, file) in [
        ("clip-vit-b32-vision", "vision", "vision.onnx"),
        ("clip-vit-b32-text", "text", "text.onnx"),
    ] {
        let body = std::fs::read(models.join(file)).expect("read a test model");
        manifest.push_str(&format!(
            "[[model]]\nname = \"{name}\"\nrole = \"{role}\"\nurl = \"URL/{name}.onnx\"\nsize = {}\nsha256 = \"{}\"\n\n",
            body.len(),
            convoi_models::sha256_bytes(&body)
        ));
        files.push((format!("/{name}.onnx"), body));
    }
    let url = serve(files);
    let manifest_path = root.join("test-models.toml");
    std::fs::write(&manifest_path, manifest.replace("URL", &url)).unwrap();

    let bin = env!("CARGO_BIN_EXE_convoi");
    // The names the block fetches are the built-in manifest's (the real
    // download, from Hugging Face, is the same code with its URLs).
    let list = Command::new(bin)
        .args(["models", "list", "--dir"])
        .arg(&root)
        .output()
        .expect("run convoi models list");
    let list = String::from_utf8_lossy(&list.stdout);
    for name in ["clip-vit-b32-vision", "clip-vit-b32-text"] {
        assert!(
            list.lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "the built-in manifest has no {name}:\n{list}"
        );
    }
    let stand_ins: [(&str, String); 5] = [
        (
            "python3 -m venv /tmp/ort && /tmp/ort/bin/pip install onnxruntime==1.22.1",
            format!("ln -s {} /tmp/ort", venv_of(&ort).display()),
        ),
        ("sudo runuser -u convoi -- ", String::new()),
        ("sudo ", String::new()),
        ("target/release/convoi", built.display().to_string()),
        (
            "convoi models fetch ",
            format!(
                "convoi models fetch --manifest {} ",
                manifest_path.display()
            ),
        ),
    ];
    let mut found = [false; 5];
    let mut script = String::from("set -euo pipefail\n");
    let lines = install_lines();
    assert!(
        lines
            .last()
            .is_some_and(|l| l.contains("check-config --strict")),
        "the install block checks its config with --strict: {lines:?}"
    );
    for line in lines {
        if line.starts_with("cargo build") || line.starts_with("sudo useradd") {
            continue;
        }
        let mut l = line.clone();
        for (i, (from, to)) in stand_ins.iter().enumerate() {
            if l.contains(from) {
                found[i] = true;
                l = l.replace(from, to);
            }
        }
        script.push_str(&under_root(&l, &root));
        script.push('\n');
    }
    for (i, (from, _)) in stand_ins.iter().enumerate() {
        assert!(
            found[i],
            "the install block no longer has {from:?}:\n{script}"
        );
    }
    let path = format!(
        "{}:{}",
        root.join("usr/local/bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut child = Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(common::repo())
        .env("PATH", path)
        // Only what the block sets up may be used: no library, key or
        // credential of the test's own environment.
        .env_remove("ORT_DYLIB_PATH")
        .env_remove("OPENAI_API_KEY")
        .env_remove("CREDENTIALS_DIRECTORY")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run bash");
    // The key the block reads with `read -rs KEY`.
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(b"sk-convoi-install-test\n")
        .unwrap();
    let out = child.wait_with_output().expect("bash ends");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "the install block failed:\n{script}\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
    );
    // The installed binary has no debug info but links to its split-off
    // file, which has the line tables a backtrace reads.
    let installed = root.join("usr/local/bin/convoi");
    let debug_file = root.join("usr/lib/debug/usr/local/bin/convoi.debug");
    let sections = |path: &Path| {
        let out = Command::new("readelf")
            .args(["-S", "-W"])
            .arg(path)
            .output()
            .expect("run readelf (binutils)");
        assert!(out.status.success(), "readelf -S {}", path.display());
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let bin_sections = sections(&installed);
    assert!(
        !bin_sections.contains(".debug_info") && !bin_sections.contains(".debug_line"),
        "the installed binary still has debug info:\n{bin_sections}"
    );
    assert!(
        bin_sections.contains(".gnu_debuglink") && bin_sections.contains(".symtab"),
        "the installed binary lacks its debug link or its symbols:\n{bin_sections}"
    );
    let debug_sections = sections(&debug_file);
    assert!(
        debug_sections.contains(".debug_line"),
        "{} has no line tables:\n{debug_sections}",
        debug_file.display()
    );
    let link = Command::new("readelf")
        .args(["--string-dump=.gnu_debuglink"])
        .arg(&installed)
        .output()
        .expect("run readelf");
    assert!(
        String::from_utf8_lossy(&link.stdout).contains("convoi.debug"),
        "{}",
        String::from_utf8_lossy(&link.stdout)
    );

    let config = root.join("etc/convoi/convoi.toml");
    assert!(
        stdout.contains(&format!(
            "{}: ok, runs CoNVOI once the VLM's key is found, plain DWA without it",
            config.display()
        )),
        "{stdout}"
    );
    let models_dir = root.join("var/lib/convoi/models");
    assert!(
        stdout.contains(&format!(
            "context detection: CLIP ({} + {} on ONNX Runtime CPU",
            models_dir.join("clip-vit-b32-vision.onnx").display(),
            models_dir.join("clip-vit-b32-text.onnx").display()
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("clip-vit-b32-vision: downloaded") && stdout.contains("verified"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&config).unwrap();
    assert!(
        text.contains(&format!(
            "\nonnxruntime = \"{}\"",
            root.join("opt/onnxruntime/lib").join(readme_ort).display()
        )),
        "{text}"
    );

    // With the credential the service is given, the same file runs CoNVOI.
    use std::os::unix::fs::PermissionsExt;
    let credentials = root.join("etc/convoi/credentials");
    let key = credentials.join("openai-api-key");
    assert_eq!(
        std::fs::read_to_string(&key).unwrap(),
        "sk-convoi-install-test"
    );
    assert_eq!(
        std::fs::metadata(&key).unwrap().permissions().mode() & 0o777,
        0o600
    );
    let out = Command::new(bin)
        .args(["check-config", "--strict"])
        .arg(&config)
        .env_remove("ORT_DYLIB_PATH")
        .env_remove("OPENAI_API_KEY")
        .env("CREDENTIALS_DIRECTORY", &credentials)
        .output()
        .expect("run check-config");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains(&format!("{}: ok, runs CoNVOI\n", config.display()))
            && stdout.contains("  VLM: openai gpt-4o\n"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&root);
}
