"""Checkpoints of the STS-GCN lower-limb predictor and the runtime predictor built from one.

:class:`STSGCNPredictor` implements ``agribot.perception.fusion.LimbPredictor``: given a
history of fused lower-limb frames (T, 6, 4) in the current robot frame it returns the next
T' frames (T', 6, 3); the fuser uses the first of them as P_pre (seed 001 Eq 1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from models.checkpoint_io import read_checkpoint
from models.tracking.stsgcn import STSGCN, NumpySTSGCN, STSGCNConfig, denormalise, normalise

FORMAT = "agribot-tracking-stsgcn/1"
DEFAULT_WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "tracking.pt"


class WeightsError(RuntimeError):
    """A tracking weights file that is missing, unreadable or not of this format."""


def save_checkpoint(model: STSGCN, path: Path, meta: dict) -> None:
    """Write ``model`` with its config and training metadata to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": FORMAT, "config": model.config.to_dict(), "state_dict": model.state_dict(),
                "meta": meta}, path)  # fmt: skip


def load_checkpoint(path: Path | str) -> tuple[STSGCN, dict]:
    """Load an eval-mode :class:`STSGCN`; raise :class:`WeightsError` naming the file."""
    path = Path(path)
    ckpt = read_checkpoint(path, FORMAT, "tracking weights", WeightsError, "train with `agribot train tracking`")
    try:
        model = STSGCN(STSGCNConfig.from_dict(ckpt["config"]))
        model.load_state_dict(ckpt["state_dict"])
    except Exception as exc:
        raise WeightsError(f"tracking weights {path}: does not fit the model ({exc})") from exc
    return model.eval(), ckpt


class STSGCNPredictor:
    """Runtime lower-limb predictor (NumPy forward of a trained :class:`STSGCN`)."""

    def __init__(self, model: STSGCN) -> None:
        self.net = NumpySTSGCN(model)
        self.frames_in = model.config.frames_in
        self.frames_out = model.config.frames_out
        self.frame_period = model.config.frame_period

    @classmethod
    def from_file(cls, path: Path | str = DEFAULT_WEIGHTS) -> STSGCNPredictor:
        model, _ = load_checkpoint(path)
        return cls(model)

    def predict(self, history: np.ndarray) -> np.ndarray:
        """History (T, 6, 4) [x, y, z [m], ω] -> predicted frames (T', 6, 3) [m], same frame."""
        x, anchor = normalise(history)
        return denormalise(self.net(x), anchor)

    def predict_batch(self, histories: np.ndarray) -> np.ndarray:
        """Several people at once: (N, T, 6, 4) -> (N, T', 6, 3); row i equals ``predict(histories[i])``."""
        x, anchor = normalise(histories)
        return denormalise(self.net(x), anchor)

