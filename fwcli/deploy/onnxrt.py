"""onnx and onnxruntime, imported where needed with an install hint, and sessions as flying needs them."""

from __future__ import annotations

from pathlib import Path

from fwcli.errors import UserError

INSTALL_HINT = 'export and the onnx runtimes need the deploy extra: pip install -e ".[deploy]"'


def onnx_libs():
    try:
        import onnx
        import onnxruntime
    except ImportError:
        raise UserError(INSTALL_HINT) from None
    return onnx, onnxruntime


def session(path: Path):
    """An onnxruntime session on one thread: one episode per worker, one worker per core."""
    _, ort = onnx_libs()
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
