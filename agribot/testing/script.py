"""Scripted recogniser outputs keyed by worker name: what the gesture and activity recognisers
"see" in a test, without animating anyone or knowing which track the tracker gave whom.

:class:`Script` collects spans (``worker``, label, from, to); :class:`TreeHarness
<agribot.testing.harness.TreeHarness>` reads them for its named workers, and
:meth:`Script.recogniser` makes a recogniser for a simulated mission that looks up, each tick,
who is behind a track (the simulator's truth) and answers with that worker's scripted label.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from agribot.core.vocabulary import ACTIVITY_CLASSES, is_command
from agribot.gestures import GESTURES
from agribot.recognisers.base import Estimate

Kind = Literal["gesture", "activity", "command"]
#: [s] how long a scripted gesture is held by default: long enough for the command gate's
#: default hold (0.3 s) at 10 Hz, short of its re-arm (0.5 s) so it fires once.
GESTURE_HOLD = 1.0
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Span:
    """``label`` at ``confidence`` for the worker named ``worker`` over [start, end) [s].

    ``kind`` ``gesture`` and ``activity`` are recogniser outputs; ``command`` is a command event
    given straight to the tree (past the gesture recogniser and the command gate) at ``start``.
    """

    worker: str
    kind: Kind
    label: str
    start: float
    end: float
    confidence: float = CONFIDENCE
    gesture: str = ""  # a command span: the gesture it is said to come from


class Script:
    """Scripted recogniser outputs, by worker name (a fluent builder: each method returns the script).

    >>> s = Script().gesture("anna", "left_hand_wave", at=1.0).activity("anna", "loading", start=5, end=9)
    >>> s.label("gesture", "anna", 1.5), s.label("activity", "anna", 10.0)
    (('left_hand_wave', 0.95), None)

    Where spans overlap, the one added last wins (an activity for the whole run, then a flicker).
    """

    def __init__(self, spans: Iterable[Span] = ()) -> None:
        self.spans: list[Span] = list(spans)

    def gesture(self, worker: str, label: str, at: float, hold: float = GESTURE_HOLD,
                confidence: float = CONFIDENCE) -> Script:  # fmt: skip
        """``worker``'s gesture recogniser says ``label`` from ``at`` for ``hold`` seconds."""
        if label not in GESTURES:
            raise KeyError(f"unknown gesture {label!r}; known: {', '.join(sorted(GESTURES))}")
        return self._add(Span(worker, "gesture", label, float(at), float(at) + float(hold), confidence))

    def activity(self, worker: str, label: str, start: float = 0.0, end: float = math.inf,
                 confidence: float = CONFIDENCE) -> Script:  # fmt: skip
        """``worker``'s activity recogniser says ``label`` over [start, end) [s]."""
        if label not in ACTIVITY_CLASSES:
            raise KeyError(f"unknown activity {label!r}; known: {', '.join(ACTIVITY_CLASSES)}")
        return self._add(Span(worker, "activity", label, float(start), float(end), confidence))

    def command(self, worker: str, command: str, at: float, gesture: str = "scripted") -> Script:
        """``worker`` gives ``command`` at ``at`` [s], straight to the tree (no gesture, no gate);
        for :class:`~agribot.testing.harness.TreeHarness` only."""
        if not is_command(command):
            raise KeyError(f"unknown command {command!r}: register it first (agribot.core.vocabulary)")
        return self._add(Span(worker, "command", command, float(at), float(at), CONFIDENCE, gesture))

    def _add(self, span: Span) -> Script:
        if not span.worker:
            raise ValueError("a scripted span needs a worker name")
        if span.end < span.start:
            raise ValueError(f"span of {span.worker!r} ends ({span.end:g} s) before it starts ({span.start:g} s)")
        self.spans.append(span)
        return self

    @property
    def workers(self) -> list[str]:
        """The workers named, in order of first appearance."""
        return list(dict.fromkeys(s.worker for s in self.spans))

    def label(self, kind: Kind, worker: str, t: float) -> tuple[str, float] | None:
        """(label, confidence) of ``worker``'s ``kind`` recogniser at ``t`` [s], or None."""
        for s in reversed(self.spans):
            if s.kind == kind and s.worker == worker and s.start <= t + 1e-9 < s.end:
                return s.label, s.confidence
        return None

    def commands_between(self, worker: str, t0: float, t1: float) -> list[tuple[str, str]]:
        """(command, gesture) events of ``worker`` scripted in [t0, t1) [s]."""
        out = []
        for s in self.spans:
            if s.kind == "command" and s.worker == worker and t0 - 1e-9 <= s.start < t1 - 1e-9:
                out.append((s.label, s.gesture))
        return out

    def recogniser(self, kind: Literal["gesture", "activity"], name_of: Callable[[int], str] | None = None,
                   ) -> ScriptedWorkerRecogniser:  # fmt: skip
        """A recogniser answering with this script's ``kind`` labels for whoever is behind a track;
        ``name_of(track_id) -> worker`` may be bound later (:func:`agribot.testing.run_mission` does)."""
        if any(s.kind == "command" for s in self.spans):
            raise ValueError("Script.command() events go straight to a TreeHarness's tree, not through a recogniser")
        return ScriptedWorkerRecogniser(self, kind, name_of)


class ScriptedWorkerRecogniser:
    """The recogniser protocol over a :class:`Script`: ``update(track_id, t, skeleton)`` answers
    with the scripted label of the worker behind ``track_id`` (``name_of``), or None."""

    def __init__(self, script: Script, kind: Literal["gesture", "activity"],
                 name_of: Callable[[int], str] | None = None) -> None:  # fmt: skip
        self.script, self.kind, self.name_of = script, kind, name_of

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        if self.name_of is None:
            raise RuntimeError("the scripted recogniser does not know who is behind a track: bind name_of first")
        worker = self.name_of(track_id)
        found = self.script.label(self.kind, worker, t) if worker else None
        return Estimate(found[0], found[1], t) if found is not None else None

    def forget(self, track_id: int) -> None:
        """The script keeps no per-track state."""
