"""Calibrate the recogniser's distance-dependent hysteresis on *training* subjects.

Far from the robot a person's arm is a few pixels and a hand to the head or a reach for a
crate is read, confidently, as a raise, a wave or "come": a confidence threshold does not
remove those false commands, a longer agreement does. This step picks
:class:`agribot.recognisers.gesture.FarHysteresis` (``far_m`` [m], ``far_agree`` windows)
and the margin by which a window's top class must beat ``standing`` (else it votes ``standing``)
from a grid:

1. calibration streams: :func:`models.gesture.synth.idle_stream` of every kind
   (standing, walking, harvest), ``streams`` per kind of ``seconds`` each, people from the
   *training* split, random streams ``[seed, 1, 6, kind, j]`` (never the evaluation's
   ``[seed, 3, kind]`` / test subjects), default sensor;
2. calibration clips: ``clips`` per command class, training subjects, random streams
   ``[seed, 1, 7, class, k]``, default sensor, a 1 s lead-in (as the evaluation's);
3. every window's class probabilities and distance are computed once, then each grid point
   is replayed through the recogniser's own :class:`LabelHysteresis` and the runtime's
   :class:`agribot.commands.CommandGateFilter` (mission defaults);
4. the chosen point has the fewest false commands per 10 calibration minutes among those
   that lose at most ``DETECTION_BUDGET`` of the clips' command detection against the plain
   hysteresis (ties: more detection, then the shorter hysteresis).

Deterministic for a seed. Run by ``agribot train gesture`` (result stored in the weights'
``meta["streaming"]``), or alone on existing weights: ``agribot train gesture --calibrate-only``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.gestures import default_command_map
from agribot.mission import Camera, CommandGate, Perception
from agribot.recognisers.base import Estimate
from agribot.recognisers.gesture import AGREE, FarHysteresis, LabelHysteresis, window_distance
from models.gesture.features import RATE_HZ, WINDOW_SAMPLES, arms_readable, window_features
from models.gesture.lstm import GestureModel, StreamingClassifier
from models.gesture.synth import SPLIT_STREAMS, STREAM_KINDS, idle_stream, make_clip, sample_subject

DETECTION_BUDGET = 0.04  # largest accepted loss of command detection (share of clips)
FAR_GRID_M = (6.0, 7.0, 8.0)
FAR_AGREE_GRID = (AGREE, 6, 8, 10, 12, 14, 16)
MARGIN_GRID = (0.0, 0.3, 0.5, 0.7, 0.9)  # p(top) - p(standing) a window needs to vote for a gesture
LEAD_IN_S = 1.0  # [s] a clip's first frame held before it


@dataclass(frozen=True)
class Recorded:
    """Per-window probabilities (W, C) (NaN rows: unreadable) and distances (W,) [m] of one
    person's 10 Hz stream; ``label``: the gesture performed (None for an idle stream)."""

    probs: np.ndarray
    distance: np.ndarray
    label: str | None


def _windows(clf: StreamingClassifier, n_classes: int, frames: np.ndarray, label: str | None) -> Recorded:
    """Every 10 Hz window of ``frames`` (T, 17, 4) through the streaming classifier."""
    T = WINDOW_SAMPLES
    w = np.stack([frames[i:i + T] for i in range(len(frames) - T + 1)])
    ok = arms_readable(w)
    p = np.full((len(w), n_classes), np.nan)
    if ok.any():
        p[ok] = clf.many(window_features(w[ok]))
    return Recorded(p, window_distance(w), label)


def calibration_sequences(model: GestureModel, seed: int, n_subjects: int, streams: int = 16,
                          seconds: float = 120.0, clips: int = 40) -> list[Recorded]:  # fmt: skip
    """The calibration streams and clips (training subjects only), classified once."""
    stream = SPLIT_STREAMS["train"]
    subjects = [sample_subject(np.random.default_rng([seed, stream, 0, i])) for i in range(n_subjects)]
    clf, n_classes = model.streaming(), len(model.classes)
    out = []
    for ki, kind in enumerate(STREAM_KINDS):
        for j in range(streams):
            rng = np.random.default_rng([seed, stream, 6, ki, j])
            _, frames, _ = idle_stream(kind, seconds, rng, subjects[int(rng.integers(0, n_subjects))])
            out.append(_windows(clf, n_classes, frames, None))
    cmap = default_command_map()
    lead = round(LEAD_IN_S * RATE_HZ)
    for ci, label in enumerate(model.classes):
        if label not in cmap:
            continue
        for k in range(clips):
            rng = np.random.default_rng([seed, stream, 7, ci, k])
            sid = int(rng.integers(0, n_subjects))
            clip = make_clip(label, rng, subjects[sid], sid, Perception(), Camera())
            frames = np.concatenate([np.repeat(clip.frames[:1], lead, axis=0), clip.frames])
            out.append(_windows(clf, n_classes, frames, label))
    return out


def replay(seq: Recorded, classes: Sequence[str], far: FarHysteresis, gate: CommandGate,
           agree: int = AGREE) -> list[str]:  # fmt: skip
    """The gestures whose commands fire on ``seq`` (recogniser hysteresis + runtime gate)."""
    hyst = LabelHysteresis(agree, far, list(classes).index("standing") if "standing" in classes else None)
    flt = CommandGateFilter(gate, default_command_map())
    fired = []
    for i, (p, d) in enumerate(zip(seq.probs, seq.distance, strict=True)):
        t = i / RATE_HZ
        c = hyst.step(None if np.isnan(p[0]) else p, float(d))
        ev = flt.update(0, None if c is None else Estimate(classes[c], float(p[c]), t), t)
        if ev is not None:
            fired.append(ev.gesture)
    return fired


def score(seqs: Sequence[Recorded], classes: Sequence[str], far: FarHysteresis,
          gate: CommandGate | None = None) -> dict[str, float]:  # fmt: skip
    """False commands per 10 min on the idle streams, detection and wrong commands on clips."""
    gate = gate or CommandGate()
    false, minutes, hits, wrong, n = 0, 0.0, 0, 0, 0
    for s in seqs:
        fired = replay(s, classes, far, gate)
        if s.label is None:
            false += len(fired)
            minutes += (len(s.probs) + WINDOW_SAMPLES - 1) / RATE_HZ / 60.0
        else:
            n += 1
            hits += s.label in fired
            wrong += any(g != s.label for g in fired)
    return {"false_per_10_min": 10.0 * false / max(minutes, 1e-9), "detection": hits / max(n, 1),
            "wrong_command": wrong / max(n, 1), "minutes": minutes, "clips": n}  # fmt: skip


def calibrate(model: GestureModel, seed: int, n_subjects: int, streams: int = 16, seconds: float = 120.0,
              clips: int = 40) -> dict[str, object]:  # fmt: skip
    """Choose ``far_m``/``far_agree`` (module docstring); returns them with the grid's scores,
    ready for ``meta["streaming"]``."""
    seqs = calibration_sequences(model, seed, n_subjects, streams, seconds, clips)
    plain = score(seqs, model.classes, FarHysteresis(math.inf, AGREE))
    grid = []
    for far_m in FAR_GRID_M:
        for k in FAR_AGREE_GRID:
            for margin in MARGIN_GRID:
                r = score(seqs, model.classes, FarHysteresis(far_m, k, margin))
                grid.append({"far_m": far_m, "far_agree": k, "margin": margin,
                             **{q: round(v, 4) for q, v in r.items()}})  # fmt: skip
    ok = [g for g in grid if plain["detection"] - g["detection"] <= DETECTION_BUDGET + 1e-9]
    best = min(ok, key=lambda g: (g["false_per_10_min"], -g["detection"], g["far_agree"], g["margin"], -g["far_m"]))
    return {
        "far_m": best["far_m"], "far_agree": best["far_agree"], "margin": best["margin"],
        "calibration": {"seed": seed, "streams_per_kind": streams, "seconds": seconds, "clips_per_class": clips,
                        "detection_budget": DETECTION_BUDGET, "plain": {q: round(v, 4) for q, v in plain.items()},
                        "chosen": best, "grid": grid},
    }  # fmt: skip
