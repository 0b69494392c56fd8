"""The STS-GCN predictor: shapes, the NumPy runtime path, checkpoints, training and the shipped model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import ConstantVelocityPredictor, FusionConfig, LowerLimbFuser
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor, WeightsError, load_checkpoint, save_checkpoint
from models.tracking.stsgcn import STSGCN, NumpySTSGCN, STSGCNConfig
from models.tracking.synth import perceive, simulate_walk, truth_in_robot_frame
from models.tracking.train import TrainSpec, train


def test_forward_shape_and_numpy_path_match_torch() -> None:
    torch.manual_seed(0)
    model = STSGCN(STSGCNConfig(frames_in=10, frames_out=7)).eval()
    for p in model.parameters():  # make every branch matter
        p.data += 0.05 * torch.randn_like(p)
    x = torch.randn(3, 4, 10, 6)
    with torch.no_grad():
        y = model(x)
    assert y.shape == (3, 3, 7, 6)
    net = NumpySTSGCN(model)
    np.testing.assert_allclose(np.stack([net(xi) for xi in x.double().numpy()]), y.numpy(), atol=1e-5)


def test_checkpoint_round_trip_and_bad_files(tmp_path: Path) -> None:
    model = STSGCN(STSGCNConfig())
    save_checkpoint(model, tmp_path / "m.pt", {"note": "test"})
    loaded, ckpt = load_checkpoint(tmp_path / "m.pt")
    assert ckpt["meta"]["note"] == "test" and not loaded.training
    with pytest.raises(WeightsError, match="not found"):
        load_checkpoint(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match=r"junk\.pt"):
        load_checkpoint(tmp_path / "junk.pt")


def test_training_reduces_the_loss() -> None:
    torch.set_num_threads(1)
    spec = TrainSpec(walks=4, val_walks=2, duration=12.0, epochs=3, batch=256, lr=3e-3)
    _, meta = train(spec, STSGCNConfig(), log=lambda s: None)
    hist = meta["history"]
    assert hist[-1]["loss"] < hist[0]["loss"]
    assert np.isfinite(meta["validation"]["point_err_t1"])


def _one_step_errors(predictor, walk, skels) -> np.ndarray:  # type: ignore[no-untyped-def]
    fuser = LowerLimbFuser(predictor, FusionConfig(), 0.1)
    ref = truth_in_robot_frame(walk)[:, :4].mean(axis=1)
    errs = []
    for k in range(len(walk)):
        pose = PoseEstimate(*map(float, walk.robot[k]), 0.0)
        fp = fuser.step(0.1 * k, skels[k], pose)
        if k >= 10 and fp.predicted_point is not None:
            errs.append(np.abs(fp.predicted_point[:2] - ref[k, :2]))
    return np.asarray(errs)


@pytest.mark.parametrize("kind", ["furrow", "turns"])
def test_shipped_predictor_predicts_the_next_frame_better_than_constant_velocity(kind: str) -> None:
    predictor = STSGCNPredictor.from_file(DEFAULT_WEIGHTS)
    rng = np.random.default_rng(7)
    walk = simulate_walk(kind, rng, 25.0, follow=2.0, static_robot=False)
    skels = perceive(walk, None, rng)
    ours = _one_step_errors(predictor, walk, skels)
    cv = _one_step_errors(ConstantVelocityPredictor(0.1), walk, skels)
    assert ours.mean() < 0.03  # [m] mean |x|, |y| of the following point one tick ahead
    assert ours.mean() < 0.8 * cv.mean()
