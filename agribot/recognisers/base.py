"""The recogniser protocol and the registry that builds one by (kind, family).

Contract (shared/design.md): ``update(track_id, t, skeleton) -> Estimate | None`` where
``skeleton`` is a (17, 4) frame ``x, y, z, confidence`` in the *robot* frame (the skeleton
frame convention of :mod:`agribot.core.skeleton`: x forward, y left, z up from the ground, metres;
missing joints NaN with confidence 0), ``t`` is the frame's time [s]. ``None`` means "no
opinion yet" (e.g. the window is not full).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from agribot.config.robot import RecogniserChoice

Kind = Literal["gesture", "activity"]


@dataclass(frozen=True)
class Estimate:
    """A recogniser's answer for one person at one time.

    ``probabilities``: the class probabilities of the window behind this answer (class name ->
    probability, summing to 1), for evaluation and logging; None where the recogniser has none
    (oracle, scripted). ``label`` is the recogniser's stable answer after its own filtering
    (hysteresis, open-set margin), so it need not be the most probable class of this window.
    """

    label: str
    confidence: float  # in [0, 1]
    t: float  # time of the frame it refers to [s]
    probabilities: Mapping[str, float] | None = field(default=None, compare=False)


class Recogniser(Protocol):
    """Anything that turns a person's skeleton stream into labels."""

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        """Take one frame of person ``track_id``; return the current estimate, if any."""
        ...

    def forget(self, track_id: int) -> None:
        """Drop the state kept for a track that ended."""
        ...


@dataclass(frozen=True)
class RecogniserContext:
    """What a factory may need beyond the mission's choice.

    ``truth(track_id, t)`` gives the simulator's ground-truth label of the person behind a
    track (only the oracle and scripted families may use it; None outside the simulator).
    """

    kind: Kind
    rng: np.random.Generator
    truth: Callable[[int, float], str | None] | None = None
    tick: float = 0.1  # [s]


Factory = Callable[[RecogniserChoice, RecogniserContext], Recogniser]
_REGISTRY: dict[tuple[str, str], Factory] = {}

#: Modules that register families on import; the neural ones load torch, so lazily.
_PROVIDERS: dict[tuple[str, str], str] = {
    ("gesture", "oracle"): "agribot.recognisers.oracle",
    ("activity", "oracle"): "agribot.recognisers.oracle",
    ("gesture", "scripted"): "agribot.recognisers.oracle",
    ("activity", "scripted"): "agribot.recognisers.oracle",
    ("gesture", "neural"): "agribot.recognisers.gesture",
    ("activity", "neural"): "agribot.recognisers.activity",
}


def register_recogniser(kind: Kind, family: str) -> Callable[[Factory], Factory]:
    """Decorator: register ``factory`` as the builder of ``kind`` recognisers of ``family``."""

    def deco(factory: Factory) -> Factory:
        _REGISTRY[(kind, family)] = factory
        return factory

    return deco


def build_recogniser(choice: RecogniserChoice, context: RecogniserContext) -> Recogniser:
    """Build the recogniser a mission chose, importing its provider on first use."""
    key = (context.kind, choice.family)
    if key not in _REGISTRY and key in _PROVIDERS:
        importlib.import_module(_PROVIDERS[key])
    if key not in _REGISTRY:
        known = sorted(f for k, f in _REGISTRY if k == context.kind)
        raise KeyError(f"no {context.kind} recogniser of family {choice.family!r}; known: {known}")
    return _REGISTRY[key](choice, context)
