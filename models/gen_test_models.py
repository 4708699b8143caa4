#!/usr/bin/env python3
"""Tiny CLIP-layout ONNX models with outputs you can compute by hand, for the
convoi-clip tests (not committed: scripts/clip-test-env.sh writes them into
target/clip-test-models/).

  vision.onnx  pixel_values [N,3,224,224] float32 -> image_embeds [N,3]
               image_embeds = per-channel mean of pixel_values (ReduceMean over H, W,
               then MatMul with the 3x3 identity: the "projection").
  text.onnx    input_ids [N,77] int64, attention_mask [N,77] int64 -> text_embeds [N,3]
               text_embeds = sum over positions of mask * E[input_ids], where E is a
               [49408, 3] table that is zero except E["red"] = (1,0,0),
               E["green"] = (0,1,0), E["blue"] = (0,0,1).
  model.onnx   the combined layout of Hugging Face optimum's CLIPModel export:
               inputs input_ids [N,77] int64, pixel_values [M,3,224,224] float32,
               attention_mask [N,77] int64; outputs logits_per_image [M,N],
               logits_per_text [N,M], text_embeds [N,3], image_embeds [M,3].
               The towers are vision.onnx's and text.onnx's followed by the
               projections 2*Q (image) and 3*Q (text), Q the cyclic permutation
               (a, b, c) -> (c, a, b): image_embeds = 2 * (mean_B, mean_R, mean_G),
               text_embeds = 3 * (n_blue, n_red, n_green). Q is orthogonal and the
               scales cancel in the cosine, so the probabilities equal the separate
               models'. logits = 100 * cos(image, text).

Usage: gen_test_models.py OUT_DIR
"""
import pathlib
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

VOCAB = 49408
CONTEXT = 77
# CLIP token ids of "red</w>", "green</w>", "blue</w>" (`convoi clip tokenize "red green blue"`).
TOKENS = {"red": 736, "green": 1901, "blue": 1746}


def save(graph, path):
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)], producer_name="convoi")
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def vision(path):
    x = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, ["batch", 3, 224, 224])
    y = helper.make_tensor_value_info("image_embeds", TensorProto.FLOAT, ["batch", 3])
    proj = numpy_helper.from_array(np.eye(3, dtype=np.float32), "projection")
    nodes = [
        helper.make_node("ReduceMean", ["pixel_values"], ["means"], axes=[2, 3], keepdims=0),
        helper.make_node("MatMul", ["means", "projection"], ["image_embeds"]),
    ]
    save(helper.make_graph(nodes, "clip_vision_tiny", [x], [y], [proj]), path)


def token_table():
    """The text tower's embedding table: a one-hot row per colour token, zero elsewhere."""
    table = np.zeros((VOCAB, 3), dtype=np.float32)
    for axis, token in enumerate(TOKENS.values()):
        table[token, axis] = 1.0
    return table


def text(path):
    ids = helper.make_tensor_value_info("input_ids", TensorProto.INT64, ["batch", CONTEXT])
    mask = helper.make_tensor_value_info("attention_mask", TensorProto.INT64, ["batch", CONTEXT])
    y = helper.make_tensor_value_info("text_embeds", TensorProto.FLOAT, ["batch", 3])
    inits = [
        numpy_helper.from_array(token_table(), "token_embedding"),
        numpy_helper.from_array(np.array([2], dtype=np.int64), "axis2"),
        numpy_helper.from_array(np.array([1], dtype=np.int64), "axis1"),
    ]
    nodes = [
        helper.make_node("Gather", ["token_embedding", "input_ids"], ["embedded"], axis=0),
        helper.make_node("Cast", ["attention_mask"], ["mask_f"], to=TensorProto.FLOAT),
        helper.make_node("Unsqueeze", ["mask_f", "axis2"], ["mask_3d"]),
        helper.make_node("Mul", ["embedded", "mask_3d"], ["masked"]),
        helper.make_node("ReduceSum", ["masked", "axis1"], ["text_embeds"], keepdims=0),
    ]
    save(helper.make_graph(nodes, "clip_text_tiny", [ids, mask], [y], inits), path)


# v @ Q = (v[2], v[0], v[1]).
CYCLE = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=np.float32)


def combined(path):
    ids = helper.make_tensor_value_info("input_ids", TensorProto.INT64, ["text_batch", CONTEXT])
    pix = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, ["image_batch", 3, 224, 224])
    mask = helper.make_tensor_value_info("attention_mask", TensorProto.INT64, ["text_batch", CONTEXT])
    outs = [
        helper.make_tensor_value_info("logits_per_image", TensorProto.FLOAT, ["image_batch", "text_batch"]),
        helper.make_tensor_value_info("logits_per_text", TensorProto.FLOAT, ["text_batch", "image_batch"]),
        helper.make_tensor_value_info("text_embeds", TensorProto.FLOAT, ["text_batch", 3]),
        helper.make_tensor_value_info("image_embeds", TensorProto.FLOAT, ["image_batch", 3]),
    ]
    inits = [
        numpy_helper.from_array(token_table(), "token_embedding"),
        numpy_helper.from_array(np.array([2], dtype=np.int64), "axis2"),
        numpy_helper.from_array(np.array([1], dtype=np.int64), "axis1"),
        numpy_helper.from_array(2.0 * CYCLE, "visual_projection"),
        numpy_helper.from_array(3.0 * CYCLE, "text_projection"),
        numpy_helper.from_array(np.array(100.0, dtype=np.float32), "logit_scale"),
    ]
    nodes = [
        # Vision tower + projection.
        helper.make_node("ReduceMean", ["pixel_values"], ["means"], axes=[2, 3], keepdims=0),
        helper.make_node("MatMul", ["means", "visual_projection"], ["image_embeds"]),
        # Text tower + projection.
        helper.make_node("Gather", ["token_embedding", "input_ids"], ["embedded"], axis=0),
        helper.make_node("Cast", ["attention_mask"], ["mask_f"], to=TensorProto.FLOAT),
        helper.make_node("Unsqueeze", ["mask_f", "axis2"], ["mask_3d"]),
        helper.make_node("Mul", ["embedded", "mask_3d"], ["masked"]),
        helper.make_node("ReduceSum", ["masked", "axis1"], ["pooled"], keepdims=0),
        helper.make_node("MatMul", ["pooled", "text_projection"], ["text_embeds"]),
        # logits_per_text = logit_scale * normalise(text) @ normalise(image)^T.
        helper.make_node("ReduceL2", ["image_embeds"], ["image_norm"], axes=[1], keepdims=1),
        helper.make_node("Div", ["image_embeds", "image_norm"], ["image_unit"]),
        helper.make_node("ReduceL2", ["text_embeds"], ["text_norm"], axes=[1], keepdims=1),
        helper.make_node("Div", ["text_embeds", "text_norm"], ["text_unit"]),
        helper.make_node("Transpose", ["image_unit"], ["image_unit_t"], perm=[1, 0]),
        helper.make_node("MatMul", ["text_unit", "image_unit_t"], ["cosines"]),
        helper.make_node("Mul", ["cosines", "logit_scale"], ["logits_per_text"]),
        helper.make_node("Transpose", ["logits_per_text"], ["logits_per_image"], perm=[1, 0]),
    ]
    save(helper.make_graph(nodes, "clip_combined_tiny", [ids, pix, mask], outs, inits), path)


def main():
    out = pathlib.Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    vision(out / "vision.onnx")
    text(out / "text.onnx")
    combined(out / "model.onnx")
    print(f"wrote {out}/vision.onnx, {out}/text.onnx and {out}/model.onnx")


if __name__ == "__main__":
    main()
