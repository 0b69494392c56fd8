"""Sim-to-real check of the gesture recogniser on real Kinect recordings (never trained on).

Labelled real motion (shared/data/README.md) mapped to our vocabulary:

- UTD-MHAD a3 "right hand wave" -> ``right_hand_wave`` (8 subjects x 4 trials); the clips
  start and end at rest, so only windows inside the central 80 % of each clip count;
- UTKinect-Action3D ``waveHands`` (both hands above the head) -> ``both_hands_wave``,
  ``walk`` -> ``walking``, and the unlabelled frames between actions -> ``standing``
  (these include some turning, stepping and reaching: an honest, not a clean, label).
- UTD-MHAD a23 "walking in place" is reported apart (``walking`` without translation).

Each recording is streamed frame by frame, at its own timestamps, through the streaming
recogniser (Kinect-20 -> COCO-17 -> robot frame); an estimate counts when its whole 1 s
window lies inside one labelled span.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from agribot.recognisers.gesture import NeuralGestureRecogniser
from models.gesture.features import WINDOW_S
from models.realdata import (
    UTKINECT_FPS,
    Recording,
    data_root,
    load_utd_mhad,
    load_utkinect_labels,
    utd_mhad_files,
    utkinect_recordings,
)

NO_GESTURE = "(none)"  # the recogniser gave no estimate (arms unreadable)
EDGE_MARGIN_S = 0.3  # in-between frames this close to a labelled action are left out [s]


@dataclass(frozen=True)
class Span:
    """A labelled time span [s] of a recording."""

    start: float
    end: float
    label: str


def utkinect_spans(labels: dict[str, tuple[float, float] | None], duration: float) -> list[Span]:
    """Gesture-vocabulary spans of one UTKinect recording (module docstring)."""
    mapping = {"waveHands": "both_hands_wave", "walk": "walking"}
    actions = sorted((r[0] / UTKINECT_FPS, r[1] / UTKINECT_FPS) for r in labels.values() if r is not None)
    spans = [Span(r[0] / UTKINECT_FPS, r[1] / UTKINECT_FPS, mapping[a])
             for a, r in labels.items() if r is not None and a in mapping]  # fmt: skip
    cursor = 0.0
    for s, e in [*actions, (duration + EDGE_MARGIN_S, duration + EDGE_MARGIN_S)]:
        if s - EDGE_MARGIN_S > cursor + EDGE_MARGIN_S:
            spans.append(Span(cursor + EDGE_MARGIN_S, s - EDGE_MARGIN_S, "standing"))
        cursor = max(cursor, e)
    return spans


def stream(recogniser: NeuralGestureRecogniser, rec: Recording, spans: list[Span],
           track: int = 0) -> Iterator[tuple[str, str]]:  # fmt: skip
    """(truth, prediction) for every estimate whose window lies inside a span."""
    frames = rec.coco_robot()
    recogniser.forget(track)
    last = -np.inf
    for t, frame in zip(rec.times, frames, strict=True):
        est = recogniser.update(track, float(t), frame)
        if t - last < 0.1 - 1e-6:
            continue  # one estimate per 10 Hz tick
        last = float(t)
        for span in spans:
            if span.start <= t - WINDOW_S and t <= span.end:
                yield span.label, est.label if est is not None else NO_GESTURE
                break
    recogniser.forget(track)


def real_pairs(recogniser: NeuralGestureRecogniser,
               root: str | os.PathLike[str] | None = None) -> dict[str, list[tuple[str, str]]]:  # fmt: skip
    """(truth, prediction) pairs per source: "utkinect", "utd_a3", "utd_a23"."""
    root = data_root(root)
    out: dict[str, list[tuple[str, str]]] = {"utkinect": [], "utd_a3": [], "utd_a23": []}
    labels = load_utkinect_labels(root / "utkinect" / "joints" / "actionLabel_modified.txt")
    for rec in utkinect_recordings(root):
        spans = utkinect_spans(labels.get(rec.name, {}), float(rec.times[-1]))
        out["utkinect"] += list(stream(recogniser, rec, spans))
    for action, key, label in ((3, "utd_a3", "right_hand_wave"), (23, "utd_a23", "walking")):
        for _, _, _, path in utd_mhad_files(root, action):
            rec = load_utd_mhad(path)
            dur = float(rec.times[-1])
            span = Span(0.1 * dur, 0.9 * dur, label)
            out[key] += list(stream(recogniser, rec, [span]))
    return out


def available(root: str | os.PathLike[str] | None = None) -> bool:
    """Whether both real datasets are present under the data folder."""
    root = data_root(root)
    return (root / "utkinect" / "joints").is_dir() and (root / "utd_mhad" / "Skeleton").is_dir()
