"""onnx and onnxruntime, imported where needed with an install hint, and sessions as flying needs them."""

from __future__ import annotations

from pathlib import Path

from fwcli.errors import require


def onnx_libs():
    return require("deploy", "onnx", "onnxruntime")


def session(path: Path):
    """An onnxruntime session on one thread: one episode per worker, one worker per core."""
    _, ort = onnx_libs()
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.log_severity_level = 3  # errors only: an int8 graph's unused initialisers are no news to a user
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
