"""Gesture ensembles (models/gesture/lstm.py: GestureEnsemble, ``agribot train gesture --members``):
one weights file of several networks whose class probability is the mean of theirs, read by
the streaming recogniser, the export and the extension like a single network."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from agribot.recognisers.gesture import NeuralGestureRecogniser
from models.gesture.features import NUM_FEATURES
from models.gesture.lstm import (
    FORMAT,
    RATE_HZ,
    WINDOW_SAMPLES,
    GestureEnsemble,
    GestureLSTM,
    GestureModel,
    GestureWeightsError,
    ensemble,
    load_model,
    save_model,
)
from models.gesture.train import TrainConfig

CLASSES = ("standing", "walking", "left_hand_wave")


def _member(seed: int, classes: tuple[str, ...] = CLASSES) -> GestureModel:
    """A random network with its own, distinct feature statistics."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    return GestureModel(GestureLSTM(NUM_FEATURES, len(classes)).eval(), classes, "full",
                        rng.normal(size=NUM_FEATURES), rng.uniform(0.5, 2.0, NUM_FEATURES), {"seed": seed})  # fmt: skip


def _feats(n: int = 5) -> np.ndarray:
    return np.random.default_rng(7).normal(size=(n, WINDOW_SAMPLES, NUM_FEATURES)).astype(np.float32)


def test_an_ensembles_probability_is_its_members_mean() -> None:
    a, b, c = _member(1), _member(2), _member(3)
    ens = ensemble([a, b, c], {"note": "three"})
    want = (a.probabilities(_feats()) + b.probabilities(_feats()) + c.probabilities(_feats())) / 3
    assert isinstance(ens.net, GestureEnsemble)
    assert ens.meta == {"note": "three"}
    assert np.allclose(ens.probabilities(_feats()), want, atol=1e-6)
    assert np.allclose(ens.probabilities(_feats()).sum(-1), 1.0, atol=1e-6)
    # the members come back with their own statistics
    back = ens.members()
    assert len(back) == 3
    assert np.allclose(back[1].mean, b.mean, atol=1e-5) and np.allclose(back[1].std, b.std, rtol=1e-5)
    assert np.allclose(back[1].probabilities(_feats()), b.probabilities(_feats()), atol=1e-5)


def test_one_model_is_no_ensemble_and_mismatched_members_are_refused() -> None:
    a = _member(1)
    assert ensemble([a]).net is a.net
    with pytest.raises(ValueError, match="differ"):
        ensemble([a, _member(2, classes=("standing", "walking", "left_fist"))])
    with pytest.raises(ValueError, match="at least one"):
        ensemble([])


@pytest.mark.parametrize("backend", ["onnxruntime", "torchscript", "eager"])
def test_an_ensemble_file_streams_the_mean_on_every_backend(tmp_path: Path, backend: str) -> None:
    if backend == "onnxruntime":
        pytest.importorskip("onnxruntime")
    a, b = _member(4), _member(5)
    path = tmp_path / "ens.pt"
    save_model(ensemble([a, b], {"seed": 4}), path)
    loaded = load_model(path)
    assert len(loaded.members()) == 2
    want = (a.probabilities(_feats()) + b.probabilities(_feats())) / 2
    got = loaded.streaming(backend).many(_feats())
    assert np.allclose(got, want, atol=1e-5)
    rec = NeuralGestureRecogniser(path, backend=backend)
    assert rec.classes == CLASSES and rec.backend == backend
    # the export's graph takes the raw feature columns, like a single network's
    with torch.inference_mode():
        raw = torch.softmax(loaded.raw_net()(torch.from_numpy(_feats())), -1).numpy()
        single = torch.softmax(a.raw_net()(torch.from_numpy(_feats())), -1).numpy()
    assert np.allclose(raw, want, atol=1e-5)
    assert np.allclose(single, a.probabilities(_feats()), atol=1e-5)


def test_version_1_files_of_one_network_are_still_read(tmp_path: Path) -> None:
    a = _member(6)
    path = tmp_path / "v1.pt"
    torch.save({"format": FORMAT, "version": 1, "classes": list(a.classes), "feature_set": "full",
                "window_samples": WINDOW_SAMPLES, "rate_hz": RATE_HZ,
                "mean": torch.from_numpy(a.mean.astype(np.float32)), "std": torch.from_numpy(a.std.astype(np.float32)),
                "state_dict": a.net.state_dict(), "meta": {"seed": 6}}, path)  # fmt: skip
    model = load_model(path)
    assert isinstance(model.net, GestureLSTM) and model.meta == {"seed": 6}
    assert np.allclose(model.probabilities(_feats()), a.probabilities(_feats()), atol=1e-5)


def test_a_member_that_does_not_fit_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad_member.pt"
    save_model(ensemble([_member(1), _member(2)]), path)
    blob = torch.load(path, weights_only=True)
    blob["members"][1]["mean"] = torch.zeros(3)
    torch.save(blob, path)
    with pytest.raises(GestureWeightsError, match=r"bad_member\.pt.*statistics of shape"):
        load_model(path)
    blob["members"] = []
    torch.save(blob, path)
    with pytest.raises(GestureWeightsError, match=r"bad_member\.pt.*no network"):
        load_model(path)


def test_each_member_has_its_own_seed() -> None:
    members = TrainConfig(seed=10, members=3, real_copies=2).member_configs()
    assert [m.seed for m in members] == [10, 11, 12]
    assert all(m.members == 1 and m.real_copies == 2 for m in members)
    with pytest.raises(ValueError, match="members"):
        TrainConfig(members=0).member_configs()
