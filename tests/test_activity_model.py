"""ST-GCN shapes, checkpoints that fail loudly, and a few training steps that learn."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from models.activity.checkpoint import WeightsError, load_checkpoint, save_checkpoint
from models.activity.features import normalise_windows, window_indices
from models.activity.stgcn import STGCN, STGCNConfig
from models.activity.synth import CLASSES, make_dataset, make_subjects
from models.activity.train import TrainSpec, sample_windows, train_model

torch.set_num_threads(1)
TINY = STGCNConfig(num_classes=len(CLASSES), channels=(8, 16), strides=(1, 2), window=8)


@pytest.mark.parametrize("partition", ["spatial", "distance", "arm_body", "arm_body_distance"])
def test_stgcn_maps_windows_to_class_probabilities(partition: str) -> None:
    model = STGCN(STGCNConfig(partition=partition, num_classes=7, channels=(8, 16),
                              strides=(1, 2), window=10)).eval()  # fmt: skip
    p = model.probabilities(torch.randn(3, 4, 10, 17))
    assert p.shape == (3, 7)
    torch.testing.assert_close(p.sum(1), torch.ones(3))


def test_normalisation_centres_on_the_hips_and_removes_the_bearing() -> None:
    frames = np.zeros((1, 2, 17, 4))
    frames[..., 3] = 1.0
    frames[:, :, :, :3] = (3.0, 3.0, 1.0)  # person 45 degrees to the left of the robot
    away = 0.3 / np.sqrt(2)  # the wrist 0.3 m further from the robot
    frames[:, :, 9, :3] = (3.0 + away, 3.0 + away, 1.2)
    frames[:, 0, 4, :3] = np.nan  # one missing joint
    x = normalise_windows(frames)
    assert x.shape == (1, 4, 2, 17)
    np.testing.assert_allclose(x[0, :, 1, 9], [0.3, 0.0, 1.2, 1.0], atol=1e-6)
    np.testing.assert_allclose(x[0, :, 0, 4], 0.0)  # missing -> zeros, confidence 0


def test_causal_windows_repeat_the_first_frame() -> None:
    np.testing.assert_array_equal(window_indices(5, 3, np.array([0, 4])), [[0, 0, 0], [2, 3, 4]])


def test_checkpoint_round_trip_and_bad_files(tmp_path: Path) -> None:
    model = STGCN(TINY).eval()
    path = tmp_path / "a.pt"
    save_checkpoint(model, CLASSES, path, {"note": "test"})
    loaded, ckpt = load_checkpoint(path, CLASSES)
    x = torch.randn(2, 4, 8, 17)
    torch.testing.assert_close(loaded(x), model(x))
    assert ckpt["meta"] == {"note": "test"}

    with pytest.raises(WeightsError, match=r"missing\.pt: file not found"):
        load_checkpoint(tmp_path / "missing.pt", CLASSES)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match=r"junk\.pt: cannot be read"):
        load_checkpoint(tmp_path / "junk.pt", CLASSES)
    with pytest.raises(WeightsError, match=r"a\.pt: classes .* do not match"):
        load_checkpoint(path, ("harvest", "loading"))


def test_a_few_training_steps_reduce_the_loss() -> None:
    seqs = make_dataset(make_subjects([0]), 1, seed=3, cycles=1)
    rng = np.random.default_rng(0)
    x, y = sample_windows(seqs, 256, TINY.window, rng, boost=2.0)
    loss_fn = torch.nn.CrossEntropyLoss()
    torch.manual_seed(0)
    with torch.no_grad():
        before = float(loss_fn(STGCN(TINY).eval()(torch.from_numpy(x)), torch.from_numpy(y)))
    spec = TrainSpec(epochs=4, samples_per_epoch=512, batch=32, lr=5e-3, seed=0)
    model = train_model(TINY, seqs, spec, log=lambda *_: None)
    with torch.no_grad():
        after = float(loss_fn(model(torch.from_numpy(x)), torch.from_numpy(y)))
    assert after < 0.8 * before
