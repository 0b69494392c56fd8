"""Recognisers that read the simulator's ground truth: scripted (exact) and oracle (imperfect).

The oracle sees each person's true label ``delay`` seconds late, and per tick replaces it
with a wrong one: by the mission's confusion matrix (``confusion[true][wrong] = p``) and
with probability ``flicker`` by a uniformly chosen other label. It is for fast sweeps and
for missions that exercise the tree rather than the networks.

:class:`ScriptedRecogniser` replays a fixed schedule of spans keyed by *track id* (low level);
tests that name workers instead use the testing kit's scripts (:mod:`agribot.testing`, README
"Testing your modes"), which ask who is behind a track.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agribot.config.robot import RecogniserChoice
from agribot.core.vocabulary import ACTIVITY_LABELS
from agribot.gestures import GESTURES
from agribot.recognisers.base import Estimate, RecogniserContext, register_recogniser


class OracleRecogniser:
    """Ground truth through a delay and a confusion matrix."""

    def __init__(self, choice: RecogniserChoice, context: RecogniserContext,
                 labels: Sequence[str]) -> None:  # fmt: skip
        if context.truth is None:
            raise ValueError("the oracle recogniser needs the simulator's ground truth")
        self.choice, self.truth, self.rng = choice, context.truth, context.rng
        self.labels = tuple(labels)

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        label = self.truth(track_id, t - self.choice.delay)
        if label is None:
            return None
        row = self.choice.confusion.get(label, {})
        u = float(self.rng.random())
        acc = 0.0
        for wrong, p in row.items():
            acc += p
            if u < acc:
                return Estimate(wrong, self.choice.confidence, t)
        if self.choice.flicker > 0.0 and float(self.rng.random()) < self.choice.flicker:
            others = [lab for lab in self.labels if lab != label]
            if others:
                return Estimate(others[int(self.rng.integers(len(others)))], self.choice.confidence, t)
        return Estimate(label, self.choice.confidence, t)

    def forget(self, track_id: int) -> None:
        """The oracle keeps no per-track state."""


@dataclass(frozen=True)
class ScriptedSpan:
    """``label`` at ``confidence`` for ``track_id`` over [start, end) [s]."""

    track_id: int
    start: float
    end: float
    label: str
    confidence: float = 0.95


class ScriptedRecogniser:
    """Replays a schedule of spans: the fake for unit tests of the tree and the runtime."""

    def __init__(self, spans: Sequence[ScriptedSpan] = (), default: str | None = None) -> None:
        self.spans = tuple(spans)
        self.default = default

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        for s in self.spans:
            if s.track_id == track_id and s.start <= t < s.end:
                return Estimate(s.label, s.confidence, t)
        return Estimate(self.default, 0.9, t) if self.default is not None else None

    def forget(self, track_id: int) -> None:
        """Spans are fixed; nothing to drop."""


def _labels(kind: str) -> Sequence[str]:
    return tuple(GESTURES) if kind == "gesture" else (*ACTIVITY_LABELS, "standing", "walking")


@register_recogniser("gesture", "oracle")
@register_recogniser("activity", "oracle")
def _oracle(choice: RecogniserChoice, context: RecogniserContext) -> OracleRecogniser:
    return OracleRecogniser(choice, context, _labels(context.kind))


@register_recogniser("gesture", "scripted")
@register_recogniser("activity", "scripted")
def _scripted(choice: RecogniserChoice, context: RecogniserContext) -> OracleRecogniser:
    """In a mission, "scripted" means the script's own labels: no delay, no confusion."""
    exact = choice.model_copy(update={"delay": 0.0, "flicker": 0.0, "confusion": {}})
    return OracleRecogniser(exact, context, _labels(context.kind))
