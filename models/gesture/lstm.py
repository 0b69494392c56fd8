"""The seed-002 gesture LSTM and its weights file.

Architecture (seed 002 §2.2.5): LSTM 64 -> dropout 0.2 -> LSTM 128 -> dropout 0.2 -> LSTM 64
(tanh cells) -> dense 64 (ReLU) -> dense 32 (ReLU) -> softmax over the classes. Inputs are
standardised per feature with the training set's mean and standard deviation, which travel
in the weights file with the class list, the feature set and the window parameters.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from models.gesture.features import FEATURE_SETS, RATE_HZ, WINDOW_SAMPLES

FORMAT = "agribot-gesture-lstm"
VERSION = 1


class GestureLSTM(nn.Module):
    """Seed 002's classifier. Shape: (N, T, F) standardised features -> (N, C) logits."""

    def __init__(self, n_features: int, n_classes: int, units: tuple[int, int, int] = (64, 128, 64),
                 dense: tuple[int, int] = (64, 32), dropout: float = 0.2) -> None:  # fmt: skip
        super().__init__()
        self.lstm1 = nn.LSTM(n_features, units[0], batch_first=True)
        self.lstm2 = nn.LSTM(units[0], units[1], batch_first=True)
        self.lstm3 = nn.LSTM(units[1], units[2], batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.head = nn.Sequential(
            nn.Linear(units[2], dense[0]), nn.ReLU(),
            nn.Linear(dense[0], dense[1]), nn.ReLU(),
            nn.Linear(dense[1], n_classes),
        )  # fmt: skip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits; softmax of them is the class probability (seed 002's output layer)."""
        h, _ = self.lstm1(x)
        h, _ = self.lstm2(self.drop(h))
        h, _ = self.lstm3(self.drop(h))
        return self.head(h[:, -1])


@dataclass
class GestureModel:
    """A trained network with everything needed to use it."""

    net: GestureLSTM
    classes: tuple[str, ...]
    feature_set: str
    mean: np.ndarray  # (F,)
    std: np.ndarray  # (F,)
    meta: dict[str, Any]

    @property
    def columns(self) -> tuple[int, ...]:
        return FEATURE_SETS[self.feature_set]

    def standardise(self, feats: np.ndarray) -> np.ndarray:
        """Select this model's feature columns and standardise. (N, T, F_all) -> (N, T, F)."""
        return ((feats[..., list(self.columns)] - self.mean) / self.std).astype(np.float32)

    @torch.inference_mode()
    def probabilities(self, feats: np.ndarray) -> np.ndarray:
        """Class probabilities. Shape: (N, T, F_all) features -> (N, C)."""
        self.net.eval()
        x = torch.from_numpy(self.standardise(feats))
        return torch.softmax(self.net(x), dim=-1).numpy()

    def streaming(self) -> StreamingClassifier:
        """A copy specialised for one window at a time (traced and frozen: less overhead)."""
        return StreamingClassifier(self)


class StreamingClassifier:
    """One-window inference for the streaming recogniser. Shape: (1, T, F_all) -> (C,).

    The network is traced and frozen with TorchScript for a (1, T, F) input, which removes
    most of the Python overhead of three ``nn.LSTM`` calls; the eager network is used where
    tracing is unavailable. Same numbers either way (checked by the tests).
    """

    def __init__(self, model: GestureModel) -> None:
        self.model = model
        self._cols = list(model.columns)
        self._mean = model.mean.astype(np.float32)
        self._inv_std = (1.0 / model.std).astype(np.float32)
        model.net.eval()
        example = torch.zeros(1, WINDOW_SAMPLES, len(self._cols))
        self._forward: torch.nn.Module = model.net
        try:
            with torch.inference_mode():
                self._forward = torch.jit.freeze(torch.jit.trace(model.net, example))
        except Exception:  # tracing is an optimisation only
            self._forward = model.net

    @torch.inference_mode()
    def __call__(self, feats: np.ndarray) -> np.ndarray:
        x = (feats[..., self._cols].astype(np.float32) - self._mean) * self._inv_std
        return torch.softmax(self._forward(torch.from_numpy(x)), dim=-1)[0].numpy()


class GestureWeightsError(RuntimeError):
    """A gesture weights file that is missing, corrupt or does not fit; names the file."""


def save_model(model: GestureModel, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` (a torch file of tensors, strings and numbers only)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        {
            "format": FORMAT,
            "version": VERSION,
            "classes": list(model.classes),
            "feature_set": model.feature_set,
            "window_samples": WINDOW_SAMPLES,
            "rate_hz": RATE_HZ,
            "mean": torch.from_numpy(model.mean.astype(np.float32)),
            "std": torch.from_numpy(model.std.astype(np.float32)),
            "state_dict": model.net.state_dict(),
            "meta": model.meta,
        },
        path,
    )


def load_model(path: str | os.PathLike[str], known_classes: set[str] | None = None,
               expected_classes: tuple[str, ...] | None = None) -> GestureModel:  # fmt: skip
    """Read a weights file, failing with :class:`GestureWeightsError` naming it and the fault.

    ``known_classes``: the gesture vocabulary every class of the file must belong to;
    ``expected_classes``: the exact class list the caller needs, if any.
    """
    path = Path(path)
    if not path.is_file():
        raise GestureWeightsError(f"gesture weights file {path} does not exist "
                                  f"(train one with `agribot train gesture`)")  # fmt: skip
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a bad file
        raise GestureWeightsError(f"gesture weights file {path} is corrupt or not a torch file: "
                                  f"{type(exc).__name__}: {exc}") from None  # fmt: skip
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise GestureWeightsError(f"gesture weights file {path} is not an {FORMAT} file")
    if blob.get("version") != VERSION:
        raise GestureWeightsError(f"gesture weights file {path} has version {blob.get('version')}, "
                                  f"this code reads version {VERSION}")  # fmt: skip
    classes = tuple(blob["classes"])
    if blob.get("window_samples") != WINDOW_SAMPLES or float(blob.get("rate_hz", 0)) != RATE_HZ:
        raise GestureWeightsError(
            f"gesture weights file {path} was trained on {blob.get('window_samples')} samples at "
            f"{blob.get('rate_hz')} Hz; this code uses {WINDOW_SAMPLES} at {RATE_HZ} Hz"
        )
    if known_classes is not None and (unknown := [c for c in classes if c not in known_classes]):
        raise GestureWeightsError(f"gesture weights file {path} has classes {unknown} that are not "
                                  f"registered gestures (known: {sorted(known_classes)})")  # fmt: skip
    if expected_classes is not None and classes != tuple(expected_classes):
        raise GestureWeightsError(f"gesture weights file {path} has classes {list(classes)}, "
                                  f"expected {list(expected_classes)}")  # fmt: skip
    feature_set = blob.get("feature_set")
    if feature_set not in FEATURE_SETS:
        raise GestureWeightsError(f"gesture weights file {path} uses unknown feature set {feature_set!r}")
    n_features = len(FEATURE_SETS[feature_set])
    net = GestureLSTM(n_features, len(classes))
    try:
        net.load_state_dict(blob["state_dict"])
    except (RuntimeError, KeyError) as exc:
        raise GestureWeightsError(
            f"gesture weights file {path} does not fit the network for {len(classes)} classes and "
            f"{n_features} features: {str(exc).splitlines()[0]}"
        ) from None
    net.eval()
    mean, std = blob["mean"].numpy().astype(np.float64), blob["std"].numpy().astype(np.float64)
    if mean.shape != (n_features,) or std.shape != (n_features,):
        raise GestureWeightsError(f"gesture weights file {path} has feature statistics of shape "
                                  f"{mean.shape}, expected ({n_features},)")  # fmt: skip
    return GestureModel(net, classes, feature_set, mean, std, dict(blob.get("meta", {})))
