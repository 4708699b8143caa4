#!/usr/bin/env python3
"""A CLIP ViT-B/32 vision tower with random weights, for the convoi-clip
benchmark (not committed: ~350 MB; `CONVOI_BENCH_MODELS=1 source
scripts/clip-test-env.sh` writes it to target/clip-bench-models/).

The graph is the one Hugging Face's CLIPVisionModelWithProjection exports:

  pixel_values [1,3,224,224] float32
  -> Conv 3->768, kernel 32, stride 32, no bias      (patch embedding, 7x7 = 49 patches)
  -> flatten + transpose                             [1,49,768]
  -> class token prepended, + position embedding     [1,50,768]
  -> pre LayerNorm
  -> 12 x encoder layer:
       x += out_proj(attention(LN1(x)))              12 heads of 64, q scaled by 1/8
       x += fc2(quick_gelu(fc1(LN2(x))))             768 -> 3072 -> 768, quick_gelu(x) = x * sigmoid(1.702 x)
  -> class token (position 0) -> post LayerNorm
  -> visual projection 768 -> 512, no bias           image_embeds [1,512]

Weights are numpy normal(0, 0.02) with seed 0 (LayerNorm scales 1, biases 0),
so activations stay well inside float32's normal range. The script checks the
parameter count against the ViT-B/32 vision tower's 87,849,216 and runs the
model once with onnxruntime when it is installed.

With a second path it also writes the int8 version that onnxruntime's
dynamic quantization makes of it (weights uint8, activations quantized per
run), for comparison: the same graph with about a third of the arithmetic time
on a CPU with VNNI, at some cost in accuracy for a real model.

Usage: gen_vit_b32.py OUT.onnx [OUT_INT8.onnx]
"""
import pathlib
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

WIDTH = 768
LAYERS = 12
HEADS = 12
MLP = 3072
PATCH = 32
IMAGE = 224
GRID = IMAGE // PATCH
TOKENS = GRID * GRID + 1
EMBED = 512
# 3*32*32*768 (conv) + 768 (class) + 50*768 (positions) + 2*768 (pre LN)
# + 12 * (4*(768*768+768) + 2*2*768 + 768*3072+3072 + 3072*768+768) + 2*768 (post LN) + 768*512
EXPECTED_PARAMETERS = 87_849_216


class Graph:
    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.nodes = []
        self.inits = []
        self.parameters = 0
        self.count = 0

    def name(self, base):
        self.count += 1
        return f"{base}_{self.count}"

    def weight(self, name, shape, kind="normal"):
        if kind == "normal":
            value = self.rng.normal(0.0, 0.02, size=shape).astype(np.float32)
        elif kind == "ones":
            value = np.ones(shape, dtype=np.float32)
        else:
            value = np.zeros(shape, dtype=np.float32)
        self.inits.append(numpy_helper.from_array(value, name))
        self.parameters += value.size
        return name

    def const(self, name, value):
        self.inits.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    def node(self, op, inputs, **attrs):
        out = self.name(op.lower())
        self.nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    def linear(self, x, prefix, n_in, n_out, bias=True):
        y = self.node("MatMul", [x, self.weight(f"{prefix}.weight", (n_in, n_out))])
        if bias:
            y = self.node("Add", [y, self.weight(f"{prefix}.bias", (n_out,), "zeros")])
        return y

    def layer_norm(self, x, prefix):
        scale = self.weight(f"{prefix}.weight", (WIDTH,), "ones")
        bias = self.weight(f"{prefix}.bias", (WIDTH,), "zeros")
        return self.node("LayerNormalization", [x, scale, bias], axis=-1, epsilon=1e-5)


def build():
    g = Graph(seed=0)
    heads_shape = g.const("heads_shape", np.array([1, TOKENS, HEADS, WIDTH // HEADS], dtype=np.int64))
    merged_shape = g.const("merged_shape", np.array([1, TOKENS, WIDTH], dtype=np.int64))
    patches_shape = g.const("patches_shape", np.array([1, WIDTH, GRID * GRID], dtype=np.int64))
    q_scale = g.const("q_scale", np.array((WIDTH // HEADS) ** -0.5, dtype=np.float32))
    gelu_k = g.const("quick_gelu_k", np.array(1.702, dtype=np.float32))
    zero = g.const("zero", np.array([0], dtype=np.int64))
    one = g.const("one", np.array([1], dtype=np.int64))

    # Patch embedding.
    x = g.node(
        "Conv",
        ["pixel_values", g.weight("embeddings.patch_embedding.weight", (WIDTH, 3, PATCH, PATCH))],
        kernel_shape=[PATCH, PATCH],
        strides=[PATCH, PATCH],
    )
    x = g.node("Reshape", [x, patches_shape])
    x = g.node("Transpose", [x], perm=[0, 2, 1])
    cls = g.weight("embeddings.class_embedding", (1, 1, WIDTH))
    x = g.node("Concat", [cls, x], axis=1)
    x = g.node("Add", [x, g.weight("embeddings.position_embedding.weight", (TOKENS, WIDTH))])
    x = g.layer_norm(x, "pre_layrnorm")

    for i in range(LAYERS):
        p = f"encoder.layers.{i}"
        h = g.layer_norm(x, f"{p}.layer_norm1")
        q = g.node("Mul", [g.linear(h, f"{p}.self_attn.q_proj", WIDTH, WIDTH), q_scale])
        k = g.linear(h, f"{p}.self_attn.k_proj", WIDTH, WIDTH)
        v = g.linear(h, f"{p}.self_attn.v_proj", WIDTH, WIDTH)
        q = g.node("Transpose", [g.node("Reshape", [q, heads_shape])], perm=[0, 2, 1, 3])
        k = g.node("Transpose", [g.node("Reshape", [k, heads_shape])], perm=[0, 2, 3, 1])
        v = g.node("Transpose", [g.node("Reshape", [v, heads_shape])], perm=[0, 2, 1, 3])
        weights = g.node("Softmax", [g.node("MatMul", [q, k])], axis=-1)
        a = g.node("MatMul", [weights, v])
        a = g.node("Reshape", [g.node("Transpose", [a], perm=[0, 2, 1, 3]), merged_shape])
        x = g.node("Add", [x, g.linear(a, f"{p}.self_attn.out_proj", WIDTH, WIDTH)])
        h = g.layer_norm(x, f"{p}.layer_norm2")
        h = g.linear(h, f"{p}.mlp.fc1", WIDTH, MLP)
        h = g.node("Mul", [h, g.node("Sigmoid", [g.node("Mul", [h, gelu_k])])])
        h = g.linear(h, f"{p}.mlp.fc2", MLP, WIDTH)
        x = g.node("Add", [x, h])

    pooled = g.node("Slice", [x, zero, one, one])  # [1,1,768]: the class token
    pooled = g.node("Squeeze", [pooled, one])  # [1,768]
    pooled = g.layer_norm(pooled, "post_layernorm")
    embeds = g.linear(pooled, "visual_projection", WIDTH, EMBED, bias=False)
    g.nodes.append(helper.make_node("Identity", [embeds], ["image_embeds"]))

    graph = helper.make_graph(
        g.nodes,
        "clip_vit_b32_vision_random",
        [helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, IMAGE, IMAGE])],
        [helper.make_tensor_value_info("image_embeds", TensorProto.FLOAT, [1, EMBED])],
        g.inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="convoi")
    model.ir_version = 8
    return model, g.parameters


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    out = pathlib.Path(sys.argv[1])
    out.parent.mkdir(parents=True, exist_ok=True)
    model, parameters = build()
    if parameters != EXPECTED_PARAMETERS:
        sys.exit(f"graph has {parameters} parameters, a ViT-B/32 vision tower has {EXPECTED_PARAMETERS}")
    onnx.checker.check_model(model)
    tmp = out.with_suffix(".onnx.tmp")
    onnx.save(model, str(tmp))
    tmp.replace(out)
    print(f"wrote {out}: {parameters:,} parameters ({parameters / 1e6:.1f} M), {out.stat().st_size / 1e6:.0f} MB")
    try:
        import onnxruntime as ort
    except ImportError:
        return
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    pixels = np.random.default_rng(1).normal(size=(1, 3, IMAGE, IMAGE)).astype(np.float32)
    (embeds,) = session.run(["image_embeds"], {"pixel_values": pixels})
    assert embeds.shape == (1, EMBED) and np.isfinite(embeds).all(), embeds
    print(f"onnxruntime {ort.__version__}: image_embeds {embeds.shape}, finite")
    if len(sys.argv) == 3:
        from onnxruntime.quantization import QuantType, quantize_dynamic

        int8 = pathlib.Path(sys.argv[2])
        tmp = int8.with_suffix(".onnx.tmp")
        quantize_dynamic(str(out), str(tmp), weight_type=QuantType.QUInt8)
        tmp.replace(int8)
        print(f"wrote {int8} (dynamic int8), {int8.stat().st_size / 1e6:.0f} MB")


if __name__ == "__main__":
    main()
