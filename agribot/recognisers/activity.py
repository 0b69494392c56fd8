"""Streaming harvest/loading recogniser: the shipped ST-GCN over a sliding 10 Hz window.

Registered as the ("activity", "neural") family. Each tracked person keeps a short history
of robot-frame skeleton frames; every update samples the last ``window`` frames at 10 Hz
(the rate the model was trained at, whatever rate ``update`` is called at), normalises them
(``models/activity/features.py``) and runs the network. Labels are the model's classes:
``ACTIVITY_LABELS`` plus "standing" and "walking" (both far in Eq 15).

The forward pass runs through onnxruntime on one thread when it is installed and matches
torch (``agribot.onnxrt``; measured faster by ``agribot bench``), else through torch in
inference mode; ``backend`` says which.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import torch

from agribot.config.robot import RecogniserChoice
from agribot.core.skeleton import validate_frame
from agribot.core.vocabulary import ACTIVITY_CLASSES
from agribot.recognisers.base import Estimate, RecogniserContext, register_recogniser

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[2] / "models" / "weights" / "activity.pt"
SAMPLE_PERIOD = 0.1  # [s] the model's frame spacing (10 Hz)
TIME_TOLERANCE = 0.02  # [s] a frame this much newer than a sample time still counts
MAX_GAP = 1.0  # [s] a longer silence on a track starts its window afresh
MIN_FRAMES = 3  # frames seen before the first estimate


class NeuralActivityRecogniser:
    """The :class:`~agribot.recognisers.base.Recogniser` protocol around an ST-GCN.

    ``classes`` names the model's outputs in order; ``window`` is its input length in frames.
    """

    def __init__(self, model: torch.nn.Module, classes: tuple[str, ...], window: int,
                 backend: str = "auto", cache_key: object = None) -> None:  # fmt: skip
        from agribot.onnxrt import onnx_forward
        from models.activity.features import normalise_windows

        if backend not in ("auto", "torch", "onnxruntime"):
            raise ValueError(f"activity backend must be auto, torch or onnxruntime, got {backend!r}")
        self.model = model.eval()
        self.classes = classes
        self.window = window
        self._normalise = normalise_windows
        self._tracks: dict[int, deque[tuple[float, np.ndarray]]] = {}
        in_channels = getattr(getattr(model, "config", None), "in_channels", 4)
        self._onnx = None if backend == "torch" else onnx_forward(self.model, (1, in_channels, window, 17), cache_key)
        if backend == "onnxruntime" and self._onnx is None:
            raise RuntimeError("onnxruntime is not installed or does not match torch for this network")
        self.backend = "torch" if self._onnx is None else "onnxruntime"

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Logits of normalised windows. Shape: (1, 4, W, 17) float32 -> (1, classes)."""
        if self._onnx is not None:
            return self._onnx(x)
        with torch.inference_mode():
            return self.model(torch.from_numpy(x)).numpy()

    @classmethod
    def from_file(cls, path: Path | str) -> NeuralActivityRecogniser:
        """Load a checkpoint; a missing, corrupt or class-mismatched file raises
        ``models.activity.checkpoint.WeightsError`` naming the file."""
        from agribot.onnxrt import file_key
        from models.activity.checkpoint import load_checkpoint

        model, _ = load_checkpoint(path, ACTIVITY_CLASSES)
        return cls(model, ACTIVITY_CLASSES, model.config.window, cache_key=file_key(path))

    def _window(self, history: deque[tuple[float, np.ndarray]], t: float) -> np.ndarray:
        """The last ``window`` frames at 10 Hz ending at ``t``. Shape: (W, 17, 4)."""
        times = np.fromiter((h[0] for h in history), dtype=float, count=len(history))
        want = t - SAMPLE_PERIOD * np.arange(self.window - 1, -1, -1)
        idx = np.searchsorted(times, want + TIME_TOLERANCE, side="right") - 1
        idx = np.clip(idx, 0, len(history) - 1)  # before the first frame: repeat it
        return np.stack([history[i][1] for i in idx])

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        """Add person ``track_id``'s robot-frame frame (17, 4) at time ``t`` [s]; estimate.

        Returns None until ``MIN_FRAMES`` frames of the track are in. Raises ValueError for
        a frame not shaped (17, 4), a non-finite time or time going backwards on a track.
        """
        frame = validate_frame(skeleton)
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"activity update for track {track_id}: time {t} is not finite")
        history = self._tracks.setdefault(track_id, deque())
        if history and t < history[-1][0] - 1e-9:
            raise ValueError(f"activity update for track {track_id}: time {t} s is before "
                             f"the previous frame's {history[-1][0]} s")  # fmt: skip
        if history and t - history[-1][0] > MAX_GAP:
            history.clear()
        history.append((t, frame))
        horizon = t - SAMPLE_PERIOD * self.window - 0.5
        while history and history[0][0] < horizon:
            history.popleft()
        if len(history) < MIN_FRAMES:
            return None
        logits = self.forward(self._normalise(self._window(history, t)[None]))[0].astype(np.float64)
        e = np.exp(logits - logits.max())
        probs = e / e.sum()
        k = int(probs.argmax())
        return Estimate(self.classes[k], float(probs[k]), t, dict(zip(self.classes, map(float, probs), strict=True)))

    def forget(self, track_id: int) -> None:
        """Drop the history of a track that ended."""
        self._tracks.pop(track_id, None)


@register_recogniser("activity", "neural")
def build_neural_activity(choice: RecogniserChoice, context: RecogniserContext) -> NeuralActivityRecogniser:
    """Factory: the mission's ``weights`` file, else the shipped ``models/weights/activity.pt``."""
    path = Path(choice.weights) if choice.weights else DEFAULT_WEIGHTS
    return NeuralActivityRecogniser.from_file(path)
