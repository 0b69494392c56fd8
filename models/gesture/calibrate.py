"""Calibrate the recogniser's distance-dependent hysteresis on *training* subjects.

Far from the robot a person's arm is a few pixels and a hand to the head or a reach for a
crate is read, confidently, as a raise, a wave or "come": a confidence threshold does not
remove those false commands, a longer agreement does. This step picks
:class:`agribot.recognisers.gesture.FarHysteresis` (``far_m`` [m], ``far_agree`` windows),
the margin by which a window's top class must beat ``standing`` (else it votes ``standing``)
and a farther tier (``very_far_m`` [m], ``very_far_agree`` windows) from a grid:

1. calibration streams: :func:`models.gesture.synth.idle_stream` of every kind
   (standing, walking, harvest), ``streams`` per kind of ``seconds`` each, people from the
   *training* split, random streams ``[seed, 1, 6, kind, j]`` (never the evaluation's
   ``[seed, 3, kind]`` / test subjects), default sensor;
2. calibration attempts: ``clips`` per command class, training subjects, random streams
   ``[seed, 1, 7, class, k]``, default sensor, the gesture held 2 s after a 1 s lead-in (the
   evaluation's attempts, :func:`models.gesture.evaluate.attempts_obeyed`); and, when
   the real data folder is present, every UTD-MHAD clip of the *training* subjects s1-s5 as
   the real-data eval streams it (:func:`real_sequences`: waves as detection clips, every
   other action as non-command motion);
3. every window's class probabilities and distance are computed once (a window the network
   cannot read but :func:`models.gesture.swing.overhead_wave` can is a vote for the overhead
   class, as at run time), then each grid point
   is replayed through the recogniser's own :class:`LabelHysteresis` and the runtime's
   :class:`agribot.commands.CommandGateFilter` (mission defaults);
4. stage 1: the chosen (``far_m``, ``far_agree``, margin) has the fewest false commands per 10
   calibration minutes among the points whose *worst* command is obeyed within 3 s on at
   least the plain hysteresis's worst minus ``DETECTION_BUDGET`` of its attempts (never
   asking more than ``DETECTION_TARGET``) and where *no* command loses more than
   ``DETECTION_BUDGET`` of its own plain detection (:func:`keeps_each_command`: guarding the
   worst command alone let the margin take a tenth of the beckon's and the waves' attempts
   unseen, and in the closed loop the far beckon; ties: more detection, then the shorter
   hysteresis);
5. stage 2: on top of it, the very-far tier (or none) with the fewest false commands among
   those losing at most ``VERY_FAR_BUDGET`` more detection than stage 1's point, per command
   as well (ties alike).
   A standing worker stays where she is for minutes, so a far one sends her look-alikes at the
   far range all that time: the farthest range gets its own, small detection budget.
6. stage 3: on top of it, the swing check's threshold (:mod:`models.gesture.swing`, or none),
   the share of the last k windows a new label needs (``agree_share``: k consecutive, or a
   k-of-n vote that one look-alike window does not restart) and the margin again, jointly
   (the check may let a smaller margin reject the same look-alikes): the point with the fewest
   synthetic false commands per 10 min *plus* real ones per minute (each against its 0.5
   target; :func:`both_false`) among those where no command loses more than ``SWING_BUDGET``
   (0) of its detection against stage 2's point (:func:`keeps_each_command`: per command, as
   the check acts on the waves alone);
7. stage 4: on top of it, the swing check's elbow threshold (:data:`ELBOW_GRID`, or none): an
   arm whose wrist is out of the image is checked at its elbow
   (:func:`models.gesture.swing.with_elbows`); chosen by the same rule as stage 3 against
   stage 3's point.

Deterministic for a seed. Run by ``agribot train gesture`` (result stored in the weights'
``meta["streaming"]``), or alone on existing weights: ``agribot train gesture --calibrate-only``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.gestures import default_command_map
from agribot.mission import CommandGate
from agribot.recognisers.base import Estimate
from agribot.recognisers.gesture import AGREE, FarHysteresis, LabelHysteresis, idle_indices, window_distance
from models.gesture.features import RATE_HZ, WINDOW_SAMPLES, arms_readable, window_features
from models.gesture.lstm import GestureModel, StreamingClassifier
from models.gesture.swing import (
    SWING_SAMPLES,
    allowed,
    joint_counts,
    overhead_class,
    overhead_wave,
    swing_arms,
    swing_counts,
    with_elbows,
)
from models.gesture.synth import (
    ATTEMPT_HOLD_S,
    OBEY_WITHIN_S,
    SPLIT_STREAMS,
    STREAM_KINDS,
    command_attempt,
    idle_stream,
    sample_subject,
)
from models.realdata import data_root

DETECTION_BUDGET = 0.04  # largest accepted loss of the worst command's detection (share of attempts)
DETECTION_TARGET = 0.95  # ... but never a floor above this (issue 15: every command >= 0.95 within 3 s)
VERY_FAR_BUDGET = 0.02  # further loss accepted for the very-far tier (stage 2)
SWING_BUDGET = 0.0  # further loss accepted for the swing check and the margin chosen with it (stage 3)
STREAMS_PER_KIND = 64  # calibration idle streams per kind (x SECONDS: 128 min per kind)
SECONDS = 120.0  # [s] per calibration stream
FAR_GRID_M = (6.0, 7.0, 8.0)
FAR_AGREE_GRID = (AGREE, 6, 8, 10, 12, 14, 16)
MARGIN_GRID = (0.0, 0.3, 0.5, 0.7, 0.9)  # p(top) - p(standing) a window needs to vote for a gesture
VERY_FAR_GRID_M = (8.0, 8.5, 9.0)
VERY_FAR_AGREE_GRID = (12, 14, 16, 20)
SWING_GRID = (0.0, 0.15, 0.25, 0.35, 0.5)  # swing check thresholds [shoulder widths]; 0: no check
AGREE_SHARE_GRID = (1.0, 0.8, 0.7)  # share of the last k windows a new label needs (1: k consecutive)
ELBOW_GRID = (0.0, 0.1, 0.15, 0.2, 0.25, 0.3)  # the swing check's elbow thresholds [shoulder widths]; 0: none


@dataclass(frozen=True)
class Recorded:
    """Per-window probabilities (W, C) (NaN rows: unreadable; one-hot on the overhead class where
    the recogniser's rule reads an unreadable window, ``overhead``) and distances (W,) [m] of one
    person's 10 Hz stream; ``label``: the gesture performed (None for an idle stream), and for
    a gesture the time [s] from the stream's start its movement begins (``onset``)."""

    probs: np.ndarray
    distance: np.ndarray
    label: str | None
    onset: float = 0.0
    #: per swing threshold of :data:`SWING_GRID`, the (W, 2) wrist reversal counts of each window
    #: (:func:`models.gesture.swing.swing_counts`)
    swings: dict[float, np.ndarray] = field(default_factory=dict)
    real: bool = False  # a real recording (UTD-MHAD training subject), not a synthetic stream
    #: per elbow threshold of :data:`ELBOW_GRID`, the (W, 2) elbow reversal counts of each window
    #: (:func:`models.gesture.swing.joint_counts`), read where a wrist cannot be checked
    elbows: dict[float, np.ndarray] = field(default_factory=dict)
    #: (W,) the unreadable windows that :func:`models.gesture.swing.overhead_wave` reads as the
    #: overhead class (both hands up and waving), as the recogniser does at run time
    overhead: np.ndarray | None = None


def _windows(clf: StreamingClassifier, classes: Sequence[str], frames: np.ndarray, label: str | None,
             onset: float = 0.0, hidden_low: bool = False) -> Recorded:  # fmt: skip
    """Every 10 Hz window of ``frames`` (T, 17, 4) through the streaming classifier
    (readable by :func:`~models.gesture.features.arms_readable` with ``hidden_low``); an
    unreadable one through the overhead-wave rule, as :class:`NeuralGestureRecogniser` does."""
    T = WINDOW_SAMPLES
    w = np.stack([frames[i:i + T] for i in range(len(frames) - T + 1)])
    ok = arms_readable(w, hidden_low)
    p = np.full((len(w), len(classes)), np.nan)
    if ok.any():
        p[ok] = clf.many(window_features(w[ok]))
    # the swing check's longer windows, ending where each network window ends (unseen before the start)
    lead = SWING_SAMPLES - T
    history = np.concatenate([np.full((lead, *frames.shape[1:]), np.nan), frames]) if lead > 0 else frames
    history[:max(lead, 0), :, 3] = 0.0
    longer = np.stack([history[i:i + SWING_SAMPLES] for i in range(len(w))])
    swings = {a: swing_counts(longer, a) for a in SWING_GRID if a > 0.0}
    elbows = {e: joint_counts(longer, e, elbow=True) for e in ELBOW_GRID if e > 0.0}
    up = np.zeros(len(w), dtype=bool)
    top = overhead_class(classes)
    if top is not None and not ok.all():
        up[~ok] = overhead_wave(longer[~ok])
        p[up] = np.eye(len(classes))[top]  # the recogniser's _overhead_probs
    return Recorded(p, window_distance(w), label, onset, swings, elbows=elbows, overhead=up)


def calibration_sequences(model: GestureModel, seed: int, n_subjects: int, streams: int = STREAMS_PER_KIND,
                          seconds: float = SECONDS, clips: int = 40,
                          real_root: str | os.PathLike[str] | None = None,
                          real_folds: Mapping[int, GestureModel] | None = None) -> list[Recorded]:  # fmt: skip
    """The calibration streams and clips (training subjects only, synthetic and real), classified once.

    ``real_folds``: training subject -> a network trained with the same recipe without that
    subject's real clips (:func:`models.gesture.train.train_folds`); each subject's real clips
    are then classified by its own fold, so the real figures are those of people the network
    never saw (:mod:`models.gesture.crossfit`) instead of those it was trained on."""
    stream = SPLIT_STREAMS["train"]
    subjects = [sample_subject(np.random.default_rng([seed, stream, 0, i])) for i in range(n_subjects)]
    clf, classes = model.streaming(), model.classes
    hidden = model.hidden_arm_windows  # so that --calibrate-only reproduces the stored point
    out = []
    for ki, kind in enumerate(STREAM_KINDS):
        for j in range(streams):
            rng = np.random.default_rng([seed, stream, 6, ki, j])
            _, frames, _ = idle_stream(kind, seconds, rng, subjects[int(rng.integers(0, n_subjects))])
            out.append(_windows(clf, classes, frames, None, hidden_low=hidden))
    cmap = default_command_map()
    for ci, label in enumerate(model.classes):
        if label not in cmap:
            continue
        for k in range(clips):
            frames, onset = command_attempt(label, np.random.default_rng([seed, stream, 7, ci, k]), subjects,
                                            ATTEMPT_HOLD_S)  # fmt: skip
            out.append(_windows(clf, classes, frames, label, onset, hidden))
    if real_folds is None:
        return out + real_sequences(clf, classes, real_root, hidden_low=hidden)
    for subject, fold in sorted(real_folds.items()):
        if tuple(fold.classes) != tuple(classes):
            raise ValueError(f"fold of s{subject} has classes {fold.classes}, the weights {classes}")
        out += real_sequences(fold.streaming(), classes, real_root, (subject,), hidden_low=hidden)
    return out


def real_sequences(clf: StreamingClassifier, classes: Sequence[str],
                   root: str | os.PathLike[str] | None = None,
                   subjects: Sequence[int] | None = None, hidden_low: bool = False) -> list[Recorded]:  # fmt: skip
    """Every real UTD-MHAD clip of the *training* subjects s1-s5 as the real-data eval streams
    it (placed 3 m ahead, facing the robot, a lead-in and a tail): the right-hand waves as
    detection clips, the rest as non-command streams. Empty when the folder is absent."""
    from models.gesture.real import LEAD_IN_S, TRAIN_SUBJECTS, padded, utd_clips

    if not (data_root(root) / "utd_mhad" / "Skeleton").is_dir():
        return []
    cmap = default_command_map()
    out = []
    chosen = tuple(subjects) if subjects is not None else TRAIN_SUBJECTS
    if set(chosen) - set(TRAIN_SUBJECTS):
        raise ValueError(f"calibration uses training subjects only ({TRAIN_SUBJECTS}), got {chosen}")
    for clip in utd_clips(root, chosen):
        label = clip.label if clip.label in cmap and clip.label in classes else None
        out.append(replace(_windows(clf, classes, padded(clip.frames), label, LEAD_IN_S, hidden_low), real=True))
    return out


def replay(seq: Recorded, classes: Sequence[str], far: FarHysteresis, gate: CommandGate,
           agree: int = AGREE) -> list[tuple[float, str]]:  # fmt: skip
    """(time [s], gesture) of the commands that fire on ``seq`` (recogniser hysteresis with the
    swing check at ``far.swing_amplitude``, which a window read by the overhead rule skips, as at
    run time + runtime gate)."""
    hyst = LabelHysteresis(agree, far, idle_indices(classes))
    flt = CommandGateFilter(gate, default_command_map())
    ok = None
    if far.swing_amplitude > 0.0:
        if far.swing_amplitude not in seq.swings:
            raise ValueError(f"swing threshold {far.swing_amplitude} was not recorded (grid {SWING_GRID})")
        counts = seq.swings[far.swing_amplitude]
        if far.swing_elbow > 0.0:
            if far.swing_elbow not in seq.elbows:
                raise ValueError(f"elbow threshold {far.swing_elbow} was not recorded (grid {ELBOW_GRID})")
            counts = with_elbows(counts, seq.elbows[far.swing_elbow])
        ok = allowed(counts, swing_arms(classes))
    fired = []
    for i, (p, d) in enumerate(zip(seq.probs, seq.distance, strict=True)):
        t = i / RATE_HZ
        rule = seq.overhead is not None and bool(seq.overhead[i])
        c = hyst.step(None if np.isnan(p[0]) else p, float(d), None if ok is None or rule else ok[i])
        ev = flt.update(0, None if c is None else Estimate(classes[c], float(p[c]), t), t)
        if ev is not None:
            fired.append((t, ev.gesture))
    return fired


def score(seqs: Sequence[Recorded], classes: Sequence[str], far: FarHysteresis,
          gate: CommandGate | None = None) -> dict[str, Any]:  # fmt: skip
    """False commands per 10 min on the idle streams; on the clips, detection (the command fires
    within :data:`OBEY_WITHIN_S` of the movement's onset) overall and of the worst command
    (``detection_min``), and wrong commands."""
    gate = gate or CommandGate()
    false, minutes, wrong = 0, 0.0, 0
    by_source = {True: [0, 0.0], False: [0, 0.0]}  # real?: [false commands, minutes]
    hits: dict[str, list[bool]] = {}
    for s in seqs:
        fired = replay(s, classes, far, gate)
        if s.label is None:
            m = (len(s.probs) + WINDOW_SAMPLES - 1) / RATE_HZ / 60.0
            false += len(fired)
            minutes += m
            by_source[s.real][0] += len(fired)
            by_source[s.real][1] += m
        else:
            hits.setdefault(s.label, []).append(any(g == s.label and t - s.onset <= OBEY_WITHIN_S + 1e-9
                                                    for t, g in fired))  # fmt: skip
            wrong += any(g != s.label for _, g in fired)
    n = sum(len(v) for v in hits.values())
    return {"false_per_10_min": 10.0 * false / max(minutes, 1e-9),
            "synthetic_false_per_10_min": 10.0 * by_source[False][0] / max(by_source[False][1], 1e-9),
            "real_false_per_min": by_source[True][0] / by_source[True][1] if by_source[True][1] else 0.0,
            "detection": sum(sum(v) for v in hits.values()) / max(n, 1),
            "detection_min": min((float(np.mean(v)) for v in hits.values()), default=0.0),
            "detection_by_class": {c: float(np.mean(v)) for c, v in sorted(hits.items())},
            "wrong_command": wrong / max(n, 1), "minutes": minutes, "clips": n}  # fmt: skip


def _rounded(r: dict[str, Any]) -> dict[str, Any]:
    """Scores rounded to 4 places as stored (per-class ones too)."""
    return {q: ({c: round(x, 4) for c, x in v.items()} if isinstance(v, dict) else round(v, 4)) for q, v in r.items()}


def _point(seqs: Sequence[Recorded], classes: Sequence[str], far: FarHysteresis) -> dict[str, Any]:
    """One grid point: its parameters and scores (rounded, as stored)."""
    r = score(seqs, classes, far)
    return {"far_m": far.far_m, "far_agree": far.far_agree, "margin": far.margin, "very_far_m": far.very_far_m,
            "very_far_agree": far.very_far_agree, "swing_amplitude": far.swing_amplitude,
            "agree_share": far.agree_share, "swing_elbow": far.swing_elbow,
            **_rounded(r)}  # fmt: skip


def both_false(point: dict[str, Any]) -> float:
    """Stage 3's false-command figure: synthetic false commands per 10 min plus real ones per
    minute -- each against its issue target (0.5 per 10 simulated minutes, 0.5 per minute of real
    non-command motion), so the few real minutes weigh as much as the many synthetic ones."""
    return point["synthetic_false_per_10_min"] + point["real_false_per_min"]


def keeps_each_command(point: dict[str, Any], base: dict[str, Any], budget: float) -> bool:
    """Whether every command's detection at ``point`` is at least ``base``'s less ``budget``:
    the swing check acts on the waves only, so the worst command's detection alone would let
    it cost the waves up to that floor unseen."""
    return all(point["detection_by_class"].get(c, 0.0) >= d - budget - 1e-9
               for c, d in base["detection_by_class"].items())  # fmt: skip


def _fewest_false(points: list[dict[str, Any]], floor: float, key: Callable[[dict[str, Any]], float] | None = None,
                  keep: Callable[[dict[str, Any]], bool] | None = None) -> dict[str, Any]:  # fmt: skip
    """The point whose worst command's detection is >= ``floor`` (and, with ``keep``, that
    ``keep`` accepts) with the fewest false commands (``key``, default all false commands per
    10 min; ties: more detection, then the shorter hysteresis, the smaller margin, the smaller
    swing threshold, the larger share, the farther tiers)."""
    ok = [g for g in points if g["detection_min"] >= floor - 1e-9 and (keep is None or keep(g))]
    first = key or (lambda g: g["false_per_10_min"])
    return min(ok, key=lambda g: (first(g), -g["detection"], g["very_far_agree"], g["far_agree"], g["margin"],
                                  g.get("swing_amplitude", 0.0), -g.get("agree_share", 1.0), -g["very_far_m"],
                                  -g["far_m"]))  # fmt: skip


def calibrate(model: GestureModel, seed: int, n_subjects: int, streams: int = STREAMS_PER_KIND,
              seconds: float = SECONDS, clips: int = 40,
              real_root: str | os.PathLike[str] | None = None,
              real_folds: Mapping[int, GestureModel] | None = None) -> dict[str, object]:  # fmt: skip
    """Choose ``far_m``/``far_agree``/``margin``, then ``very_far_m``/``very_far_agree``
    (module docstring); returns them with the grids' scores, ready for ``meta["streaming"]``.
    ``real_folds``: the real clips through the subject-wise folds (:func:`calibration_sequences`)."""
    seqs = calibration_sequences(model, seed, n_subjects, streams, seconds, clips, real_root, real_folds)
    classes = model.classes
    plain = score(seqs, classes, FarHysteresis(math.inf, AGREE))
    grid = [_point(seqs, classes, FarHysteresis(far_m, k, margin))
            for far_m in FAR_GRID_M for k in FAR_AGREE_GRID for margin in MARGIN_GRID]  # fmt: skip
    stage1 = _fewest_false(grid, min(plain["detection_min"] - DETECTION_BUDGET, DETECTION_TARGET),
                           keep=lambda g: keeps_each_command(g, plain, DETECTION_BUDGET))
    near = FarHysteresis(stage1["far_m"], int(stage1["far_agree"]), stage1["margin"])
    very_far = [stage1] + [_point(seqs, classes, FarHysteresis(near.far_m, near.far_agree, near.margin, vm, k))
                           for vm in VERY_FAR_GRID_M for k in VERY_FAR_AGREE_GRID]  # fmt: skip
    stage2 = _fewest_false(very_far, stage1["detection_min"] - VERY_FAR_BUDGET,
                           keep=lambda g: keeps_each_command(g, stage1, VERY_FAR_BUDGET))
    swing = [stage2] + [_point(seqs, classes, FarHysteresis(stage2["far_m"], int(stage2["far_agree"]), margin,
                                                            stage2["very_far_m"], int(stage2["very_far_agree"]), a,
                                                            share))
                        for share in AGREE_SHARE_GRID for a in SWING_GRID for margin in MARGIN_GRID
                        if (share, a, margin) != (1.0, 0.0, stage2["margin"])]  # fmt: skip
    stage3 = _fewest_false(swing, stage2["detection_min"] - SWING_BUDGET, key=both_false,
                           keep=lambda g: keeps_each_command(g, stage2, SWING_BUDGET))
    far3 = FarHysteresis.from_meta({"streaming": stage3})  # a point holds the stored calibration's keys
    elbow = [stage3] + ([_point(seqs, classes, replace(far3, swing_elbow=e)) for e in ELBOW_GRID if e > 0.0]
                        if far3.swing_amplitude > 0.0 else [])  # fmt: skip
    best = _fewest_false(elbow, stage3["detection_min"] - SWING_BUDGET, key=both_false,
                         keep=lambda g: keeps_each_command(g, stage3, SWING_BUDGET))
    return {
        "far_m": best["far_m"], "far_agree": best["far_agree"], "margin": best["margin"],
        "very_far_m": best["very_far_m"], "very_far_agree": best["very_far_agree"],
        "swing_amplitude": best["swing_amplitude"], "agree_share": best["agree_share"],
        "swing_elbow": best["swing_elbow"],
        "calibration": {"seed": seed, "streams_per_kind": streams, "seconds": seconds, "clips_per_class": clips,
                        "real_through_folds": sorted(real_folds) if real_folds is not None else None,
                        "detection_budget": DETECTION_BUDGET, "very_far_budget": VERY_FAR_BUDGET,
                        "swing_budget": SWING_BUDGET,
                        "plain": _rounded(plain), "stage1": stage1, "stage2": stage2, "stage3": stage3,
                        "chosen": best, "grid": grid, "very_far_grid": very_far, "swing_grid": swing,
                        "elbow_grid": elbow},
    }  # fmt: skip
