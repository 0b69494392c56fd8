"""The streaming neural activity recogniser behind the recogniser registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from agribot.core.vocabulary import NEAR_ACTIVITIES
from agribot.mission import RecogniserChoice
from agribot.recognisers.activity import DEFAULT_WEIGHTS, NeuralActivityRecogniser
from agribot.recognisers.base import RecogniserContext, build_recogniser
from models.activity.checkpoint import WeightsError, save_checkpoint
from models.activity.stgcn import STGCN, STGCNConfig
from models.activity.synth import CLASSES, make_subjects, simulate_sequence

torch.set_num_threads(1)


@pytest.fixture
def tiny_weights(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    model = STGCN(STGCNConfig(num_classes=len(CLASSES), channels=(8, 16), strides=(1, 2), window=8))
    path = tmp_path / "tiny.pt"
    save_checkpoint(model.eval(), CLASSES, path, {})
    return path


def context() -> RecogniserContext:
    return RecogniserContext(kind="activity", rng=np.random.default_rng(0))


def frames(n: int) -> np.ndarray:
    seq = simulate_sequence(make_subjects([200])[0], np.random.default_rng(1), cycles=1)
    return seq.frames[:n]


def test_registry_builds_the_neural_family_from_a_weights_file(tiny_weights: Path) -> None:
    rec = build_recogniser(RecogniserChoice(family="neural", weights=str(tiny_weights)), context())
    assert isinstance(rec, NeuralActivityRecogniser)
    out = [rec.update(7, 0.1 * k, f) for k, f in enumerate(frames(5))]
    assert out[0] is None and out[1] is None
    assert out[4] is not None and out[4].label in CLASSES
    assert 0.0 < out[4].confidence <= 1.0 and out[4].t == pytest.approx(0.4)


def test_missing_weights_name_the_file(tmp_path: Path) -> None:
    choice = RecogniserChoice(family="neural", weights=str(tmp_path / "nothing.pt"))
    with pytest.raises(WeightsError, match=r"nothing\.pt: file not found"):
        build_recogniser(choice, context())


def test_bad_frames_and_backward_time_are_errors(tiny_weights: Path) -> None:
    rec = NeuralActivityRecogniser.from_file(tiny_weights)
    with pytest.raises(ValueError, match=r"\(17, 4\)"):
        rec.update(1, 0.0, np.zeros((17, 3)))
    rec.update(1, 1.0, frames(1)[0])
    with pytest.raises(ValueError, match="before the previous frame"):
        rec.update(1, 0.5, frames(1)[0])
    with pytest.raises(ValueError, match="not finite"):
        rec.update(1, float("nan"), frames(1)[0])


def test_forget_and_long_gaps_restart_the_window(tiny_weights: Path) -> None:
    rec = NeuralActivityRecogniser.from_file(tiny_weights)
    f = frames(4)
    for k in range(4):
        rec.update(3, 0.1 * k, f[k])
    rec.forget(3)
    assert rec.update(3, 0.4, f[0]) is None
    for k in range(3):
        rec.update(4, 0.1 * k, f[k])
    assert rec.update(4, 5.0, f[3]) is None  # 4.8 s of silence: a fresh window


def test_calling_faster_than_10_hz_samples_the_same_window(tiny_weights: Path) -> None:
    f = frames(30)
    slow = NeuralActivityRecogniser.from_file(tiny_weights)
    fast = NeuralActivityRecogniser.from_file(tiny_weights)
    for k in range(0, 30, 3):  # the same frames, one tenth of a second apart
        a = slow.update(1, k / 30.0, f[k])
    for k in range(28):  # ... and the frames in between, ending at the same time
        b = fast.update(1, k / 30.0, f[k])
    assert a is not None and b is not None
    assert a.label == b.label and a.confidence == pytest.approx(b.confidence, rel=1e-5)


def test_shipped_model_comes_near_for_loading_on_an_unseen_worker() -> None:
    assert DEFAULT_WEIGHTS.is_file(), f"shipped weights {DEFAULT_WEIGHTS} are missing"
    rec = NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS)
    seq = simulate_sequence(make_subjects([300])[0], np.random.default_rng(5), cycles=2)
    pred = [rec.update(0, t, f) for t, f in zip(seq.times, seq.frames, strict=True)]
    near_pred = np.array([e is not None and e.label in NEAR_ACTIVITIES for e in pred])
    true = np.array([CLASSES[i] for i in seq.labels])
    near_true = np.isin(true, list(NEAR_ACTIVITIES))
    assert (near_pred == near_true).mean() > 0.85
    assert near_pred[true == "loading"].mean() > 0.85
