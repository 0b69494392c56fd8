"""The streaming neural gesture recogniser (seed 002): per-person ring buffer -> LSTM at 10 Hz.

Each tracked person keeps the last ``HISTORY_S`` seconds of robot-frame skeleton frames.
At most every ``1 / RATE_HZ`` seconds the 1 s movement window is resampled to 10 Hz,
turned into the seed-002 angle features (:mod:`models.gesture.features`) and classified by
the shipped LSTM (``models/weights/gesture.pt``, or ``RecogniserChoice.weights``).

Output labels are gesture-vocabulary names (``"left_hand_wave"``, ``"standing"``, ...).
``None`` means no opinion: less than a full window of history yet, no agreement of
``agree`` windows yet (:class:`LabelHysteresis`), or a window in which a shoulder or elbow is
missing too often to read a gesture (then no gesture can become a command -- but the
emergency stop's both-hands wave, which a rule reads there: :func:`models.gesture.swing.overhead_wave`).
Wrists may be missing (a hand outside the image); the features flag them per sample.

Inference: :class:`models.gesture.lstm.StreamingClassifier` (onnxruntime, else
TorchScript); :meth:`NeuralGestureRecogniser.update_many` batches the windows of every
person due at a tick into one feature pass and one network call.
"""

from __future__ import annotations

import functools
import math
import os
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agribot.config.robot import RecogniserChoice
from agribot.core.skeleton import NUM_JOINTS
from agribot.gestures import GESTURES, IDLE_CLASSES
from agribot.recognisers.base import Estimate, RecogniserContext, register_recogniser
from models.gesture.features import (
    RATE_HZ,
    WINDOW_S,
    WINDOW_SAMPLES,
    SkeletonShapeError,
    arms_readable,
    fill_matrices,
    resample_window,
    window_features,
)
from models.gesture.lstm import GestureModel, load_model
from models.gesture.swing import SWING_SAMPLES, allowed, overhead_class, overhead_wave, swing_arms, swing_counts

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[2] / "models" / "weights" / "gesture.pt"
HISTORY_S = 1.8  # ring buffer length [s]: the swing check's 1.5 s (the network's window is 1 s) plus slack
SMOOTHING = 1  # windows averaged per estimate (measured by `agribot eval gesture`)
AGREE = 4  # consecutive windows that must agree before the label changes (hysteresis)
MAX_AGREE = 20  # the longest hysteresis [windows] (2 s)
_EPS = 1e-6


@dataclass(frozen=True)
class FarHysteresis:
    """Distance-dependent hysteresis, calibrated by ``agribot train gesture`` (stored in the
    weights' ``meta["streaming"]``; :mod:`models.gesture.calibrate`): beyond ``far_m`` [m]
    (median shoulder distance over the window) a new label needs ``far_agree`` agreeing
    windows instead of ``agree``, where a person is a few pixels of arm and a hand to the
    head looks like a raise. ``far_agree == agree`` or ``far_m = inf``: no change. At every
    distance, a window whose most probable class is a command and beats the most probable
    non-command class (``standing``, ``walking``, ``other``) by less than ``margin``
    (probability) votes for that non-command class (open-set rejection). A second, farther
    tier: beyond ``very_far_m`` [m] a label needs ``very_far_agree`` windows (default: none).
    ``FarHysteresis()``: the plain 4-window hysteresis."""

    far_m: float = math.inf
    far_agree: int = AGREE
    margin: float = 0.0  # a command window leading the best non-command class by less votes for it
    very_far_m: float = math.inf
    very_far_agree: int = AGREE
    #: the swing check's threshold [shoulder widths] (:mod:`models.gesture.swing`): a window votes
    #: for a gesture with a swing arm only when that wrist swung side to side; 0: no check
    swing_amplitude: float = 0.0
    #: share of the last k windows that must vote for a new label (1: all k, consecutively; less:
    #: one look-alike window among a wave's does not restart the count)
    agree_share: float = 1.0
    #: the swing check's threshold [shoulder widths] for the elbow of an arm whose wrist cannot be
    #: checked (out of the image; :func:`models.gesture.swing.with_elbows`); 0: such a window passes
    swing_elbow: float = 0.0

    def agree_at(self, distance: float, agree: int = AGREE) -> int:
        """Agreeing windows a new label needs at ``distance`` [m] (``agree`` when near)."""
        if distance > self.very_far_m:
            return self.very_far_agree
        return self.far_agree if distance > self.far_m else agree

    @classmethod
    def from_meta(cls, meta: dict) -> FarHysteresis:
        s = meta.get("streaming", {})
        return cls(float(s.get("far_m", math.inf)), int(s.get("far_agree", AGREE)), float(s.get("margin", 0.0)),
                   float(s.get("very_far_m", math.inf)), int(s.get("very_far_agree", AGREE)),
                   float(s.get("swing_amplitude", 0.0)), float(s.get("agree_share", 1.0)),
                   float(s.get("swing_elbow", 0.0)))  # fmt: skip


class LabelHysteresis:
    """One person's label filter: the reported class changes only once the last ``k``
    consecutive windows' arg-max class is the new one (with ``far.agree_share`` < 1: once that
    share of the last ``k`` votes is, the newest among them), ``k = agree`` for windows at most
    ``far.far_m`` away, ``far.far_agree`` beyond and ``far.very_far_agree`` beyond
    ``far.very_far_m`` (:meth:`FarHysteresis.agree_at`). :meth:`step` takes a window's class
    probabilities (C,) and distance [m] (None: no readable window, which restarts it) and
    returns the stable class index (None before the first agreement). ``idle``: the indices of
    the non-command classes (an int: one), which the margin rule votes for; None: margin unused."""

    def __init__(self, agree: int = AGREE, far: FarHysteresis | None = None,
                 idle: int | Sequence[int] | None = None) -> None:  # fmt: skip
        self.agree = agree
        self.far = far or FarHysteresis(far_agree=agree)
        self.idle: tuple[int, ...] = () if idle is None else (idle,) if isinstance(idle, int) else tuple(idle)
        self._tops: deque[int] = deque(maxlen=MAX_AGREE)
        self.stable: int | None = None

    def reset(self) -> None:
        self._tops.clear()
        self.stable = None

    def step(self, p: np.ndarray | None, distance: float = 0.0, votable: np.ndarray | None = None) -> int | None:
        """``votable``: (C,) bool, the classes this window may vote for (the swing check,
        :func:`models.gesture.swing.allowed`); a top class it rules out votes for the likeliest
        non-command class. None: every class."""
        if p is None:
            self.reset()
            return None
        top = int(np.argmax(p))
        if votable is not None and self.idle and not votable[top]:
            top = max(self.idle, key=lambda i: p[i])  # a "wave" whose hand never swung: not a wave
        if self.idle and top not in self.idle:
            best_idle = max(self.idle, key=lambda i: p[i])
            if p[top] - p[best_idle] < self.far.margin:
                top = best_idle  # not clearly more than a non-command class: a look-alike, not a signal
        self._tops.append(top)
        k = self.far.agree_at(distance, self.agree)
        last = list(self._tops)[-k:]
        if len(last) < k:
            return self.stable
        if self.far.agree_share >= 1.0:
            if len(set(last)) == 1:
                self.stable = last[0]
            return self.stable
        # k-of-n: the newest window's class takes over once it holds the share of the last k
        # (and is the newest vote, so a label never changes to one the person has stopped showing)
        need = math.ceil(self.far.agree_share * k - 1e-9)
        if last.count(top) >= need:
            self.stable = top
        return self.stable


def idle_indices(classes: Sequence[str]) -> tuple[int, ...]:
    """Indices of the non-command classes (:data:`agribot.gestures.IDLE_CLASSES`) in ``classes``."""
    return tuple(i for i, c in enumerate(classes) if c in IDLE_CLASSES)


def window_distance(windows: np.ndarray) -> np.ndarray:
    """Median horizontal distance [m] of the shoulders over each window. (N, T, 17, 4) -> (N,);
    NaN where no shoulder is seen (such windows are unreadable anyway)."""
    xy = windows[:, :, 5:7, :2]
    d = np.sqrt(xy[..., 0] ** 2 + xy[..., 1] ** 2)
    d = np.where(windows[:, :, 5:7, 3] > 0, d, np.nan).reshape(len(windows), -1)
    # The median of each row's finite values: sorted, NaN last (np.nanmedian takes a masked-array
    # path for small arrays that cost a quarter of a whole update).
    d.sort(axis=1)
    n = np.isfinite(d).sum(axis=1)
    rows = np.arange(len(d))
    lo, hi = d[rows, np.maximum(n - 1, 0) // 2], d[rows, n // 2]  # the two middle values (n >= 1)
    return np.where(n > 0, 0.5 * (lo + hi), np.nan)


@dataclass
class _Track:
    times: deque[float] = field(default_factory=lambda: deque(maxlen=256))
    frames: deque[np.ndarray] = field(default_factory=lambda: deque(maxlen=256))
    last_eval: float = -math.inf
    last: Estimate | None = None
    probs: deque[np.ndarray] = field(default_factory=lambda: deque(maxlen=8))
    hysteresis: LabelHysteresis = field(default_factory=LabelHysteresis)  # the label reported


class NeuralGestureRecogniser:
    """Seed-002 LSTM gesture recogniser behind the :class:`Recogniser` protocol.

    ``weights``: a file written by ``agribot train gesture`` (default: the shipped one).
    Loading fails with :class:`models.gesture.lstm.GestureWeightsError` naming the file when
    it is missing, corrupt, or has classes that are not registered gestures.
    ``smoothing``: the estimate is the mean class probability of the last ``smoothing``
    consecutive windows (1: no smoothing); a window without an opinion restarts the mean.
    ``agree``: hysteresis: the reported label changes only once the last ``agree``
    consecutive windows' most probable class is the new one (a brief look-alike movement,
    such as reaching for a crate, does not become a gesture); until then the previous
    label is reported with its current probability, and nothing before the first agreement.
    Beyond the weights' calibrated distance a longer hysteresis applies (:class:`FarHysteresis`,
    ``far``: override it). Measured by ``agribot eval gesture`` (false commands per 10 min
    against command detection).
    ``backend``: the inference engine (:data:`models.gesture.lstm.BACKENDS`; default
    onnxruntime when installed, else TorchScript).
    """

    def __init__(self, weights: str | os.PathLike[str] | None = None, smoothing: int = SMOOTHING,
                 backend: str | None = None, agree: int = AGREE,
                 far: FarHysteresis | None = None) -> None:  # fmt: skip
        if smoothing < 1:
            raise ValueError(f"smoothing must be >= 1 window, got {smoothing}")
        self.smoothing = smoothing
        self.agree = agree
        self.weights = Path(weights) if weights is not None else DEFAULT_WEIGHTS
        self.model: GestureModel = load_model(self.weights, known_classes=set(GESTURES))
        self.far = far or FarHysteresis.from_meta(self.model.meta)
        if not 0.0 < self.far.agree_share <= 1.0:
            raise ValueError(f"agree_share must be in (0, 1], got {self.far.agree_share}")
        for name, k in (("agree", agree), ("far_agree", self.far.far_agree),
                        ("very_far_agree", self.far.very_far_agree)):  # fmt: skip
            if not 1 <= k <= MAX_AGREE:
                raise ValueError(f"{name} must be 1-{MAX_AGREE} windows, got {k}")
        self.classes = self.model.classes
        self._idle = idle_indices(self.classes)
        self._swing_arms = swing_arms(self.classes)
        self._swing_checked = self.far.swing_amplitude > 0.0 and bool((self._swing_arms >= 0).any())
        self._overhead = overhead_class(self.classes)  # read by rule in windows the network cannot read
        self._classify = self.model.streaming(backend)
        self.backend = self._classify.backend
        fill_matrices(WINDOW_SAMPLES)  # built here (about 10 ms), not in the first 10 Hz tick
        self._tracks: dict[int, _Track] = {}

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        """Take person ``track_id``'s frame at time ``t`` [s]; return the current estimate.

        ``skeleton``: (17, 4) robot-frame x, y, z [m], confidence (the frame convention of
        :mod:`agribot.core.skeleton`). The estimate's ``probabilities`` are this window's class
        probabilities (before the hysteresis and the open-set margin). Raises
        :class:`SkeletonShapeError` (a ``ValueError``) for any other shape or a non-finite
        ``t``. A time earlier than the track's last frame restarts the track's history.
        """
        return self.update_many([(track_id, t, skeleton)])[0]

    def update_many(self, items: Sequence[tuple[int, float, np.ndarray]]) -> list[Estimate | None]:
        """:meth:`update` for several people's frames of one tick, with one feature pass and
        one network call for all windows due (cheaper per person than separate calls)."""
        due: list[tuple[int, _Track, float, np.ndarray]] = []
        out: list[Estimate | None] = []
        for i, (track_id, t, skeleton) in enumerate(items):
            track = self._push(track_id, t, skeleton)
            out.append(track.last)
            if t - track.last_eval < 1.0 / RATE_HZ - _EPS:
                continue  # between 10 Hz evaluations: keep the last estimate
            track.last_eval = t
            if t - track.times[0] < WINDOW_S - 1.0 / RATE_HZ - 0.05:
                self._reset(track)
                track.last = out[i] = None  # not a full window of history yet
                continue
            due.append((i, track, t, self._window(track, t)))
        if not due:
            return out
        windows = due[0][3][None] if len(due) == 1 else np.stack([w for *_, w in due])
        readable = arms_readable(windows)
        distance = window_distance(windows)
        overhead = np.zeros(len(due), dtype=bool)
        if self._overhead is not None and not readable.all():
            longer = np.stack([self._window(track, t, SWING_SAMPLES)
                               for (_, track, t, _), ok in zip(due, readable, strict=True) if not ok])  # fmt: skip
            overhead[~readable] = overhead_wave(longer)  # hands up in the last 1 s, waving over 1.5 s
        swing_ok = None
        if readable.any():
            probs = self._classify.many(window_features(windows[readable]))
            swing_ok = self._swing_gate([(track, t) for (_, track, t, _), ok in zip(due, readable, strict=True)
                                         if ok], probs) if self._swing_checked else None  # fmt: skip
        k = 0
        for (i, track, t, _), ok, up, dist in zip(due, readable, overhead, distance, strict=True):
            if not ok and not up:
                self._reset(track)
                track.last = out[i] = None
                continue
            if ok:
                track.probs.append(probs[k])
                ok_classes = None if swing_ok is None else swing_ok[k]
                k += 1
            else:  # an arm hidden, both hands up and waving: the overhead class by rule, held as any label
                track.probs.append(self._overhead_probs())
                ok_classes = None
            recent = list(track.probs)[-self.smoothing:]
            p = recent[0] if len(recent) == 1 else functools.reduce(np.add, recent) / len(recent)  # np.mean's sum
            c = track.hysteresis.step(p, float(dist), ok_classes)
            if c is None:
                track.last = out[i] = None  # no agreement yet
                continue
            probs_w = dict(zip(self.classes, p.tolist(), strict=True))
            track.last = out[i] = Estimate(self.classes[c], float(p[c]), float(t), probs_w)
        return out

    def _overhead_probs(self) -> np.ndarray:
        """The class probabilities an :func:`~models.gesture.swing.overhead_wave` window stands
        for: all on the overhead class (the emergency stop's both-hands wave)."""
        p = np.zeros(len(self.classes))
        p[self._overhead] = 1.0
        return p

    def _swing_gate(self, due: Sequence[tuple[_Track, float]], probs: np.ndarray) -> np.ndarray | None:
        """(N, C) classes each readable window (its track and time) may vote for (the swing
        check over the last :data:`~models.gesture.swing.SWING_SAMPLES`), or None when the check
        is off. Only windows whose top class has a swing arm are measured (the 10 Hz tick does no
        work for the others)."""
        if not self._swing_checked:
            return None
        out = np.ones(probs.shape, dtype=bool)
        need = np.flatnonzero(self._swing_arms[np.argmax(probs, axis=1)] >= 0)
        if len(need):
            longer = np.stack([self._window(*due[j], SWING_SAMPLES) for j in need])
            counts = swing_counts(longer, self.far.swing_amplitude, self.far.swing_elbow)
            out[need] = allowed(counts, self._swing_arms)
        return out

    @staticmethod
    def _reset(track: _Track) -> None:
        track.probs.clear()
        track.hysteresis.reset()

    def _push(self, track_id: int, t: float, skeleton: np.ndarray) -> _Track:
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
            track = self._tracks[track_id] = _Track(hysteresis=LabelHysteresis(self.agree, self.far, self._idle))
        track.times.append(float(t))
        track.frames.append(frame)
        while track.times and track.times[0] < t - HISTORY_S:
            track.times.popleft()
            track.frames.popleft()
        return track

    @staticmethod
    def _window(track: _Track, t: float, n: int = WINDOW_SAMPLES) -> np.ndarray:
        """The (n, 17, 4) window ending at ``t`` (default the network's T); frames already on
        the 10 Hz grid are used as they are (the runtime's case), anything else is resampled."""
        # plain floats: np.allclose costs more than the comparison for ten numbers
        if len(track.times) >= n and all(abs(track.times[-n + k] - (t - (n - 1 - k) / RATE_HZ)) <= 1e-6
                                         for k in range(n)):  # fmt: skip
            return np.stack([track.frames[-n + k] for k in range(n)])
        return resample_window(np.fromiter(track.times, float), np.stack(track.frames), t, n)

    def forget(self, track_id: int) -> None:
        """Drop the ring buffer of a track that ended."""
        self._tracks.pop(track_id, None)


@register_recogniser("gesture", "neural")
def build_neural_gesture(choice: RecogniserChoice, context: RecogniserContext) -> NeuralGestureRecogniser:
    """Factory for missions: ``recognisers: {gesture: neural}`` (optionally ``weights:``)."""
    del context  # the neural recogniser needs no ground truth and no randomness
    return NeuralGestureRecogniser(choice.weights)
