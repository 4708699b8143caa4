# Sourced by scripts/test-all: ONNX Runtime from the PyPI wheel, the tiny
# CLIP test models and Pillow's reference preprocessing, in .venv/ and
# target/clip-test-models/ (both git-ignored).
# Idempotent: does nothing that is already done. Exports ORT_DYLIB_PATH and
# CONVOI_CLIP_TEST_MODELS for the convoi-clip tests, and CONVOI_ORT_OPENVINO
# (ONNX Runtime with the OpenVINO execution provider).
CLIP_PIP_PACKAGES="onnxruntime==1.22.1 onnx==1.18.0 numpy==2.2.6 pillow==13.0.0"
CLIP_STAMP=.venv/.convoi-clip-packages
if [ "$(cat "$CLIP_STAMP" 2>/dev/null)" != "$CLIP_PIP_PACKAGES" ]; then
    [ -x .venv/bin/python ] || python3 -m venv .venv
    # shellcheck disable=SC2086
    .venv/bin/python -m pip install --quiet --disable-pip-version-check $CLIP_PIP_PACKAGES
    echo "$CLIP_PIP_PACKAGES" > "$CLIP_STAMP"
fi
# The ONNX Runtime of the onnxruntime-openvino wheel (OpenVINO inside), for the
# OpenVINO execution-provider tests. Its own directory: both wheels are
# the Python package "onnxruntime".
CLIP_OPENVINO_PACKAGE="onnxruntime-openvino==1.24.1"
CLIP_OPENVINO_DIR=.venv/onnxruntime-openvino
if [ "$(cat "$CLIP_OPENVINO_DIR/.convoi-package" 2>/dev/null)" != "$CLIP_OPENVINO_PACKAGE" ]; then
    rm -rf "$CLIP_OPENVINO_DIR"
    .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --target "$CLIP_OPENVINO_DIR" "$CLIP_OPENVINO_PACKAGE"
    echo "$CLIP_OPENVINO_PACKAGE" > "$CLIP_OPENVINO_DIR/.convoi-package"
fi
CONVOI_ORT_OPENVINO="$(ls "$PWD/$CLIP_OPENVINO_DIR"/onnxruntime/capi/libonnxruntime.so.1.* | head -n 1)"
export CONVOI_ORT_OPENVINO
ORT_DYLIB_PATH="$(ls "$PWD"/.venv/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.1.* | head -n 1)"
export ORT_DYLIB_PATH
export CONVOI_CLIP_TEST_MODELS="$PWD/target/clip-test-models"
if [ ! -f "$CONVOI_CLIP_TEST_MODELS/model.onnx" ] || [ models/gen_test_models.py -nt "$CONVOI_CLIP_TEST_MODELS/model.onnx" ]; then
    .venv/bin/python models/gen_test_models.py "$CONVOI_CLIP_TEST_MODELS"
fi
# Pillow's preprocessing of generated PNGs, for the bit-exactness test of the resize.
CLIP_PILLOW_REF=crates/convoi-clip/tests/fixtures/gen_pillow_reference.py
if [ ! -f "$CONVOI_CLIP_TEST_MODELS/pillow/case_0.npy" ] || [ "$CLIP_PILLOW_REF" -nt "$CONVOI_CLIP_TEST_MODELS/pillow/case_0.npy" ]; then
    .venv/bin/python "$CLIP_PILLOW_REF" "$CONVOI_CLIP_TEST_MODELS/pillow"
fi
# Opt-in (CONVOI_BENCH_MODELS=1): the ViT-B/32-shaped random-weight vision model
# (~350 MB) and its dynamic-int8 version for `cargo bench -p convoi-clip --bench vit_b32`.
export CONVOI_CLIP_BENCH_MODEL="$PWD/target/clip-bench-models/vit-b32-vision.onnx"
if [ "${CONVOI_BENCH_MODELS:-0}" = 1 ]; then
    CLIP_BENCH_INT8="${CONVOI_CLIP_BENCH_MODEL%.onnx}-int8.onnx"
    if [ ! -f "$CLIP_BENCH_INT8" ] || [ models/gen_vit_b32.py -nt "$CLIP_BENCH_INT8" ]; then
        .venv/bin/python models/gen_vit_b32.py "$CONVOI_CLIP_BENCH_MODEL" "$CLIP_BENCH_INT8"
    fi
fi
