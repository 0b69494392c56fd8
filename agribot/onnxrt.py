"""A torch network run through onnxruntime (one thread) when that is installed, else nothing.

:func:`onnx_forward` exports the network to ONNX in memory, opens a single-threaded
onnxruntime session and checks it against torch on a random input (largest absolute difference
at most ``PARITY``); it returns ``None`` -- the caller keeps torch -- when onnxruntime is not
installed (optional extra ``agribot[onnx]``), ``AGRIBOT_ONNX=0`` is set, the export fails or
parity does not hold. Sessions are cached per ``key`` (say, the weights file and its mtime) so
a sweep running many missions in one process exports each network once.
"""

from __future__ import annotations

import io
import os
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

PARITY = 1e-4  # largest |torch - onnxruntime| accepted on the check input
_SESSIONS: dict[Any, Callable[[np.ndarray], np.ndarray] | None] = {}


def onnx_enabled() -> bool:
    """Whether onnxruntime is importable and not switched off with ``AGRIBOT_ONNX=0``."""
    if os.environ.get("AGRIBOT_ONNX", "1") == "0":
        return False
    try:
        import onnxruntime  # noqa: F401
    except ModuleNotFoundError:
        return False
    return True


def _session(net: torch.nn.Module, shape: tuple[int, ...]) -> Callable[[np.ndarray], np.ndarray] | None:
    import onnxruntime as ort

    net = net.eval()
    x = torch.from_numpy(np.random.default_rng(0).standard_normal(shape).astype(np.float32))
    buf = io.BytesIO()
    try:
        with warnings.catch_warnings():  # the TorchScript exporter is deprecated; if it goes, torch is kept
            warnings.simplefilter("ignore", DeprecationWarning)
            torch.onnx.export(net, (x,), buf, input_names=["input"], output_names=["output"], dynamo=False)
    except Exception:  # an exporter without this op, a missing onnx package: keep torch
        return None
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.log_severity_level = 3
    session = ort.InferenceSession(buf.getvalue(), opts, providers=["CPUExecutionProvider"])
    run = session.run

    def forward(inp: np.ndarray) -> np.ndarray:
        return run(None, {"input": inp})[0]

    with torch.inference_mode():
        ref = net(x).numpy()
    if not np.max(np.abs(forward(x.numpy()) - ref)) <= PARITY:
        return None
    return forward


def onnx_forward(net: torch.nn.Module, shape: tuple[int, ...],
                 key: Any = None) -> Callable[[np.ndarray], np.ndarray] | None:  # fmt: skip
    """``f(x: float32 array of `shape`) -> output array`` through onnxruntime, or None (use torch).

    ``key``: cache the session under this hashable (None: no caching, e.g. an in-memory model).
    """
    if not onnx_enabled():
        return None
    if key is not None and (key, shape) in _SESSIONS:
        return _SESSIONS[(key, shape)]
    forward = _session(net, shape)
    if key is not None:
        _SESSIONS[(key, shape)] = forward
    return forward


def file_key(path: os.PathLike[str] | str) -> tuple[str, int, int]:
    """A cache key naming a weights file's current version: (resolved path, mtime [ns], size)."""
    st = os.stat(path)
    return (os.path.realpath(path), st.st_mtime_ns, st.st_size)
