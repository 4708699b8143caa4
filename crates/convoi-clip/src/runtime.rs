//! Finding and loading the ONNX Runtime shared library (`ort` with
//! `load-dynamic`). ort panics on a missing or too old library, so the path is
//! checked here first and the loading is guarded.

use crate::error::ClipError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The oldest ONNX Runtime whose C API this build asks for (ort's API level 17).
pub const MIN_VERSION: &str = "1.17";

/// Where to look when neither the config nor `ORT_DYLIB_PATH` names the
/// library (after the directories of `LD_LIBRARY_PATH`).
const USUAL_DIRS: &[&str] = &[
    "/usr/local/lib",
    "/usr/lib",
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/opt/onnxruntime/lib",
];

/// `dir/libonnxruntime.so`, else its newest versioned file
/// (`libonnxruntime.so.1.22.1`, as the PyPI wheel and tarballs ship it).
fn library_in(dir: &Path) -> Option<PathBuf> {
    let plain = dir.join("libonnxruntime.so");
    if plain.is_file() {
        return Some(plain);
    }
    let mut versioned: Vec<(Vec<u64>, PathBuf)> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let version = name.strip_prefix("libonnxruntime.so.")?;
            let parts: Option<Vec<u64>> = version.split('.').map(|p| p.parse().ok()).collect();
            Some((parts?, e.path()))
        })
        .filter(|(_, p)| p.is_file())
        .collect();
    versioned.sort();
    versioned.pop().map(|(_, p)| p)
}

/// The directories searched for the library, in order.
fn search_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os("LD_LIBRARY_PATH")
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default();
    dirs.extend(USUAL_DIRS.iter().map(PathBuf::from));
    dirs
}

/// The library to load: `configured` if given, else `$ORT_DYLIB_PATH`, else the first usual location that exists.
pub fn find_library(configured: Option<&Path>) -> Result<PathBuf, ClipError> {
    let candidate = configured.map(Path::to_path_buf).or_else(|| {
        std::env::var_os("ORT_DYLIB_PATH")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    });
    if let Some(path) = candidate {
        return if path.is_file() {
            Ok(path)
        } else {
            Err(ClipError::Runtime(format!(
                "ONNX Runtime library {} does not exist (pass its path or set ORT_DYLIB_PATH to a libonnxruntime.so of version {MIN_VERSION} or newer)",
                path.display()
            )))
        };
    }
    let dirs = search_dirs();
    dirs.iter().find_map(|d| library_in(d)).ok_or_else(|| {
        ClipError::Runtime(format!(
            "no ONNX Runtime library found: pass its path or set ORT_DYLIB_PATH to libonnxruntime.so (version {MIN_VERSION} or newer; the PyPI onnxruntime wheel ships one in onnxruntime/capi/); looked for libonnxruntime.so[.VERSION] in {}",
            dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
        ))
    })
}

/// The process-wide environment (ort loads one library per process).
static ENVIRONMENT: OnceLock<Result<(ort::environment::Environment, PathBuf), String>> =
    OnceLock::new();

/// Load ONNX Runtime from [`find_library`]`(configured)` once per process and return its environment.
/// A later call with another path gets the first library (ort cannot load two).
pub fn environment(
    configured: Option<&Path>,
) -> Result<&'static ort::environment::Environment, ClipError> {
    let path = find_library(configured)?;
    let loaded = ENVIRONMENT.get_or_init(|| {
        let builder = ort::init_from(&path).map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        // ort panics when the library's C API is older than it needs: turn that into an error.
        let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| builder.with_name("convoi").build()));
        match built {
            Ok(Ok(env)) => Ok((env, path.clone())),
            Ok(Err(e)) => Err(format!("{}: {e}", path.display())),
            Err(_) => Err(format!(
                "{} is not a usable ONNX Runtime (too old? version {MIN_VERSION} or newer is needed)",
                path.display()
            )),
        }
    });
    match loaded {
        Ok((env, _)) => Ok(env),
        Err(message) => Err(ClipError::Runtime(message.clone())),
    }
}

/// The library [`environment`] loaded, once it has.
pub fn loaded_library() -> Option<&'static Path> {
    match ENVIRONMENT.get() {
        Some(Ok((_, path))) => Some(path),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_yields_the_plain_name_else_the_newest_version() {
        let dir = std::env::temp_dir().join(format!("convoi-ort-dir-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        assert_eq!(library_in(&dir), None);
        for v in ["1.9.0", "1.22.1", "1.17.3"] {
            std::fs::write(dir.join(format!("libonnxruntime.so.{v}")), b"").expect("write");
        }
        std::fs::write(dir.join("libonnxruntime.so.1.x"), b"").expect("write");
        assert_eq!(library_in(&dir), Some(dir.join("libonnxruntime.so.1.22.1")));
        std::fs::write(dir.join("libonnxruntime.so"), b"").expect("write");
        assert_eq!(library_in(&dir), Some(dir.join("libonnxruntime.so")));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn missing_configured_library_is_a_clear_error() {
        let err = find_library(Some(Path::new("/nonexistent/libonnxruntime.so")))
            .expect_err("missing file");
        let text = err.to_string();
        assert!(
            text.contains("/nonexistent/libonnxruntime.so") && text.contains("does not exist"),
            "{text}"
        );
    }
}
