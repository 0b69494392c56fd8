"""The activity recogniser through onnxruntime: same estimates as torch, torch when it is absent."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.recognisers.activity import DEFAULT_WEIGHTS, NeuralActivityRecogniser
from models.activity.checkpoint import load_checkpoint
from models.activity.synth import CLASSES, make_subjects, simulate_sequence

pytest.importorskip("onnxruntime", reason="optional extra agribot[onnx] not installed")


def _pair(backend: str) -> tuple[NeuralActivityRecogniser, NeuralActivityRecogniser]:
    model, _ = load_checkpoint(DEFAULT_WEIGHTS, CLASSES)
    torch_rec = NeuralActivityRecogniser(model, CLASSES, model.config.window, backend="torch")
    return torch_rec, NeuralActivityRecogniser(model, CLASSES, model.config.window, backend=backend)


def test_onnxruntime_gives_the_torch_estimates() -> None:
    torch_rec, ort_rec = _pair("onnxruntime")
    assert (torch_rec.backend, ort_rec.backend) == ("torch", "onnxruntime")
    seq = simulate_sequence(make_subjects([901])[0], np.random.default_rng(3), cycles=1)
    n = 0
    for t, f in zip(seq.times[::3], seq.frames[::3], strict=True):
        a, b = torch_rec.update(0, float(t), f), ort_rec.update(0, float(t), f)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            assert a.label == b.label and abs(a.confidence - b.confidence) < 1e-5
            n += 1
    assert n > 20


def test_shipped_recogniser_uses_onnxruntime_unless_switched_off(monkeypatch: pytest.MonkeyPatch) -> None:
    assert NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS).backend == "onnxruntime"
    monkeypatch.setenv("AGRIBOT_ONNX", "0")
    assert NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS).backend == "torch"
    with pytest.raises(RuntimeError):
        _pair("onnxruntime")


def test_unknown_backend_is_refused() -> None:
    with pytest.raises(ValueError):
        _pair("tensorrt")


def test_without_onnxruntime_the_recogniser_falls_back_to_torch(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # import now raises ModuleNotFoundError
    rec = NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS)
    assert rec.backend == "torch"
    frame = np.zeros((17, 4))
    frame[:, 2], frame[:, 3] = 1.0, 0.9
    frame[:, 0] = 3.0
    assert [rec.update(0, 0.1 * k, frame) is None for k in range(4)] == [True, True, False, False]
