"""The pose-backend registry: shipped backends by name, lazy heavy imports, install hints."""

from __future__ import annotations

import subprocess
import sys

import pytest

from agribot.pose import backend_names, build_backend


def test_shipped_backends_are_registered_by_name() -> None:
    assert {"mediapipe", "yolo-onnx"} <= set(backend_names())


def test_registering_imports_neither_mediapipe_nor_onnxruntime() -> None:
    code = (
        "import sys, agribot.pose\n"
        "heavy = [m for m in ('mediapipe', 'onnxruntime') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "print(' '.join(agribot.pose.backend_names()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "mediapipe" in out.stdout.split() and "yolo-onnx" in out.stdout.split()


def test_unknown_backend_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown pose backend 'openpose'.*mediapipe.*yolo-onnx"):
        build_backend("openpose")


def test_mediapipe_missing_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # makes `import mediapipe` fail, as in the main venv
    with pytest.raises(ImportError, match=r'pip install "agribot\[mediapipe\]".*numpy<2|numpy<2.*agribot\[mediapipe\]'):
        build_backend("mediapipe")


def test_onnxruntime_missing_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(ImportError, match=r'pip install "agribot\[onnx\]"'):
        build_backend("yolo-onnx", model="any.onnx")


def test_mediapipe_refuses_models_that_would_download() -> None:
    for complexity in (0, 2):
        with pytest.raises(ValueError, match="not available offline"):
            build_backend("mediapipe", model_complexity=complexity)
