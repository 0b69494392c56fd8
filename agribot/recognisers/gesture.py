"""The streaming neural gesture recogniser (seed 002): per-person ring buffer -> LSTM at 10 Hz.

Each tracked person keeps the last ``HISTORY_S`` seconds of robot-frame skeleton frames.
At most every ``1 / RATE_HZ`` seconds the 1 s movement window is resampled to 10 Hz,
turned into the seed-002 angle features (:mod:`models.gesture.features`) and classified by
the shipped LSTM (``models/weights/gesture.pt``, or ``RecogniserChoice.weights``).

Output labels are gesture-vocabulary names (``"left_hand_wave"``, ``"standing"``, ...).
``None`` means no opinion: less than a full window of history yet, or a window in which any
shoulder, elbow or wrist is missing too often to read a gesture (then no gesture can ever
become a command).
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agribot.gestures import GESTURES
from agribot.mission import RecogniserChoice
from agribot.recognisers.base import Estimate, RecogniserContext, register_recogniser
from agribot.skeleton import NUM_JOINTS
from models.gesture.features import (
    RATE_HZ,
    WINDOW_S,
    SkeletonShapeError,
    arms_readable,
    resample_window,
    window_features,
)
from models.gesture.lstm import GestureModel, load_model

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[2] / "models" / "weights" / "gesture.pt"
HISTORY_S = 1.3  # ring buffer length [s]: the window plus slack for irregular frames
_EPS = 1e-6


@dataclass
class _Track:
    times: deque[float] = field(default_factory=lambda: deque(maxlen=256))
    frames: deque[np.ndarray] = field(default_factory=lambda: deque(maxlen=256))
    last_eval: float = -math.inf
    last: Estimate | None = None


class NeuralGestureRecogniser:
    """Seed-002 LSTM gesture recogniser behind the :class:`Recogniser` protocol.

    ``weights``: a file written by ``agribot train gesture`` (default: the shipped one).
    Loading fails with :class:`models.gesture.lstm.GestureWeightsError` naming the file when
    it is missing, corrupt, or has classes that are not registered gestures.
    """

    def __init__(self, weights: str | os.PathLike[str] | None = None) -> None:
        self.weights = Path(weights) if weights is not None else DEFAULT_WEIGHTS
        self.model: GestureModel = load_model(self.weights, known_classes=set(GESTURES))
        self.classes = self.model.classes
        self._tracks: dict[int, _Track] = {}

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        """Take person ``track_id``'s frame at time ``t`` [s]; return the current estimate.

        ``skeleton``: (17, 4) robot-frame x, y, z [m], confidence. Raises
        :class:`SkeletonShapeError` (a ``ValueError``) for any other shape or a non-finite
        ``t``. A time earlier than the track's last frame restarts the track's history.
        """
        frame = np.asarray(skeleton, dtype=np.float64)
        if frame.shape != (NUM_JOINTS, 4):
            raise SkeletonShapeError(
                f"gesture recogniser: skeleton for track {track_id} must have shape (17, 4) "
                f"(COCO-17 x, y, z, confidence in the robot frame), got {frame.shape}"
            )
        if not math.isfinite(t):
            raise SkeletonShapeError(f"gesture recogniser: time must be finite, got {t}")
        track = self._tracks.get(track_id)
        if track is None or (track.times and t < track.times[-1] - _EPS):
            track = self._tracks[track_id] = _Track()
        track.times.append(float(t))
        track.frames.append(frame)
        while track.times and track.times[0] < t - HISTORY_S:
            track.times.popleft()
            track.frames.popleft()
        if t - track.last_eval < 1.0 / RATE_HZ - _EPS:
            return track.last
        track.last_eval = t
        track.last = self._estimate(track, t)
        return track.last

    def _estimate(self, track: _Track, t: float) -> Estimate | None:
        if t - track.times[0] < WINDOW_S - 1.0 / RATE_HZ - 0.05:
            return None  # not a full window of history yet
        window = resample_window(np.fromiter(track.times, float), np.stack(track.frames), t)[None]
        if not bool(arms_readable(window)[0]):
            return None
        probs = self.model.probabilities(window_features(window))[0]
        k = int(np.argmax(probs))
        return Estimate(self.classes[k], float(probs[k]), float(t))

    def forget(self, track_id: int) -> None:
        """Drop the ring buffer of a track that ended."""
        self._tracks.pop(track_id, None)


@register_recogniser("gesture", "neural")
def build_neural_gesture(choice: RecogniserChoice, context: RecogniserContext) -> NeuralGestureRecogniser:
    """Factory for missions: ``recognisers: {gesture: neural}`` (optionally ``weights:``)."""
    del context  # the neural recogniser needs no ground truth and no randomness
    return NeuralGestureRecogniser(choice.weights)
