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


def text(path):
    ids = helper.make_tensor_value_info("input_ids", TensorProto.INT64, ["batch", CONTEXT])
    mask = helper.make_tensor_value_info("attention_mask", TensorProto.INT64, ["batch", CONTEXT])
    y = helper.make_tensor_value_info("text_embeds", TensorProto.FLOAT, ["batch", 3])
    table = np.zeros((VOCAB, 3), dtype=np.float32)
    for axis, token in enumerate(TOKENS.values()):
        table[token, axis] = 1.0
    inits = [
        numpy_helper.from_array(table, "token_embedding"),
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


def main():
    out = pathlib.Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    vision(out / "vision.onnx")
    text(out / "text.onnx")
    print(f"wrote {out}/vision.onnx and {out}/text.onnx")


if __name__ == "__main__":
    main()
