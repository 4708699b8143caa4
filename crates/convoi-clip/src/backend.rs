//! Which ONNX Runtime execution provider runs the models.
//!
//! - [`Backend::Cpu`]: ONNX Runtime's own CPU provider (MLAS), in every
//!   ONNX Runtime build, including the PyPI `onnxruntime` wheel.
//! - [`Backend::OpenVino`]: the OpenVINO execution provider on the CPU, in
//!   the ONNX Runtime that the PyPI `onnxruntime-openvino` wheel ships
//!   (`onnxruntime/capi/libonnxruntime.so.1.*`, with OpenVINO beside it).
//!   On x86 it encodes a ViT-B/32 image about 7 % faster than MLAS in f32,
//!   and in [`Precision::Bf16`] about twice as fast on CPUs with AVX512-BF16
//!   or AMX (OpenVINO computes in f32 on CPUs without them).
//!
//! The provider gets the same thread count as the session
//! (`EncoderOptions::intra_threads`), so choosing OpenVINO does not take the
//! control thread's core.

use crate::error::ClipError;
use ort::ep::{ArbitrarilyConfigurableExecutionProvider, ExecutionProvider};
use ort::session::builder::SessionBuilder;
use std::fmt;
use std::path::Path;

/// The execution provider for the CLIP models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// ONNX Runtime's CPU provider, f32.
    #[default]
    Cpu,
    /// The OpenVINO execution provider on the CPU.
    OpenVino(Precision),
}

/// The arithmetic OpenVINO uses inside the model (inputs and outputs stay f32).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// f32 throughout: the same embeddings as the CPU provider to rounding.
    #[default]
    F32,
    /// bfloat16 matrix products with f32 accumulation, where the CPU has
    /// AVX512-BF16 or AMX: about half the time, embeddings within about 1e-4
    /// in cosine of the f32 ones.
    Bf16,
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Backend::Cpu => write!(f, "ONNX Runtime CPU (f32)"),
            Backend::OpenVino(Precision::F32) => write!(f, "OpenVINO CPU (f32)"),
            Backend::OpenVino(Precision::Bf16) => write!(f, "OpenVINO CPU (bf16)"),
        }
    }
}

/// OpenVINO's name for a precision (`INFERENCE_PRECISION_HINT`).
fn hint(precision: Precision) -> &'static str {
    match precision {
        Precision::F32 => "f32",
        Precision::Bf16 => "bf16",
    }
}

/// Whether the loaded ONNX Runtime has the OpenVINO execution provider.
pub fn openvino_available() -> Result<bool, ClipError> {
    ort::ep::OpenVINO::is_available()
        .map_err(|e| ClipError::Runtime(format!("cannot list the execution providers: {e}")))
}

/// Registers `backend` on `builder` for `model`, with `threads` threads.
/// OpenVINO missing from the loaded library is an error that names the library.
pub(crate) fn register(
    backend: Backend,
    builder: SessionBuilder,
    threads: usize,
    model: &Path,
) -> Result<SessionBuilder, ClipError> {
    let Backend::OpenVino(precision) = backend else {
        return Ok(builder);
    };
    if !openvino_available()? {
        let library = crate::runtime::loaded_library()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "the loaded ONNX Runtime".into());
        return Err(ClipError::Runtime(format!(
            "{library} has no OpenVINO execution provider (execution_provider = \"openvino\" needs the ONNX Runtime of the PyPI onnxruntime-openvino wheel: point onnxruntime or ORT_DYLIB_PATH at its onnxruntime/capi/libonnxruntime.so.1.*)"
        )));
    }
    // Precision through OpenVINO's own CPU configuration, so it is the same on
    // every CPU (OpenVINO would otherwise pick bf16 by itself on AMX CPUs).
    let config = format!(
        "{{\"CPU\":{{\"INFERENCE_PRECISION_HINT\":\"{}\",\"INFERENCE_NUM_THREADS\":\"{threads}\"}}}}",
        hint(precision)
    );
    let ep = ort::ep::OpenVINO::default()
        .with_device_type("CPU")
        .with_num_threads(threads)
        .with_arbitrary_config("load_config", config)
        .build()
        .error_on_failure();
    builder
        .with_execution_providers([ep])
        .map_err(|e| ClipError::Model {
            model: model.display().to_string(),
            message: format!("cannot use {backend}: {e}"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backends_name_their_provider_and_precision() {
        assert_eq!(Backend::default(), Backend::Cpu);
        assert_eq!(Backend::Cpu.to_string(), "ONNX Runtime CPU (f32)");
        assert_eq!(
            Backend::OpenVino(Precision::Bf16).to_string(),
            "OpenVINO CPU (bf16)"
        );
        assert_eq!(hint(Precision::F32), "f32");
        assert_eq!(hint(Precision::Bf16), "bf16");
    }
}
