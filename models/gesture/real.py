"""Sim-to-real checks of the gesture recogniser on real Kinect recordings.

Two checks. :func:`real_pairs` (window accuracy, below) and :func:`command_figures`, the
figures of issue 15: each real clip is streamed through the shipped streaming recogniser and
the runtime's command gate (mission defaults), the person placed :data:`PLACE_M` in front of
the robot, facing it (or turned by ``facing_deg``), at 10 Hz; reported per command class the
share of clips whose command fires / a wrong command fires / nothing fires, and per
non-command action the false commands per minute. Only evaluation subjects are used:
UTD-MHAD :data:`EVAL_SUBJECTS` and all of UTKinect (``shared/data/README.md``);
:data:`TRAIN_SUBJECTS` may be trained and calibrated on (:mod:`models.gesture.realtrain`).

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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.core.skeleton import Joint
from agribot.gestures import default_command_map
from agribot.mission import CommandGate
from agribot.recognisers.gesture import NeuralGestureRecogniser
from models.gesture.features import RATE_HZ, WINDOW_S
from models.gesture.synth import LEAD_IN_S  # the synthetic clips' lead-in: real clips get the same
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


# --- issue 15: command figures on real people ------------------------------------------------

TRAIN_SUBJECTS = (1, 2, 3, 4, 5)  # UTD-MHAD subjects that may be trained and calibrated on
EVAL_SUBJECTS = (6, 7, 8)  # UTD-MHAD subjects for evaluation only (never a choice)
PLACE_M = 3.0  # [m] the person's pelvis is placed this far in front of the robot
TAIL_S = 1.0  # [s] the clip's last frame held after it (a command may fire just after)
#: UTD-MHAD actions (shared/data/README.md).
UTD_ACTIONS: dict[int, str] = {
    1: "right arm swipe left", 2: "right arm swipe right", 3: "right hand wave", 4: "two-hand front clap",
    5: "right arm throw", 6: "cross arms in chest", 7: "basketball shoot", 8: "draw x",
    9: "draw circle clockwise", 10: "draw circle counter-clockwise", 11: "draw triangle", 12: "bowling",
    13: "front boxing", 14: "baseball swing", 15: "tennis forehand", 16: "arm curl", 17: "tennis serve",
    18: "two-hand push", 19: "knock on door", 20: "catch", 21: "pick up and throw", 22: "jogging in place",
    23: "walking in place", 24: "sit to stand", 25: "stand to sit", 26: "forward lunge",
    27: "squat (two arms stretched out)",
}  # fmt: skip
#: UTD-MHAD actions that are vocabulary classes; every other action is non-command motion.
UTD_VOCABULARY: dict[int, str] = {3: "right_hand_wave", 23: "walking"}
#: UTKinect action -> vocabulary class (the rest are non-command motion).
UTKINECT_VOCABULARY: dict[str, str] = {"waveHands": "both_hands_wave", "walk": "walking"}


def resample_to(times: np.ndarray, frames: np.ndarray, hz: float = RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """A real clip on the runtime's tick grid: per joint linear interpolation between the
    recorded frames. ``times`` (N,) [s], ``frames`` (N, 17, 4) -> (T,) and (T, 17, 4) at ``hz``;
    a joint missing in either neighbour is missing (NaN, confidence 0)."""
    grid = np.arange(float(times[0]), float(times[-1]) + 1e-9, 1.0 / hz)
    hi = np.clip(np.searchsorted(times, grid), 1, len(times) - 1)
    lo = hi - 1
    w = np.clip((grid - times[lo]) / np.maximum(times[hi] - times[lo], 1e-9), 0.0, 1.0)[:, None, None]
    out = frames[lo] * (1.0 - w) + frames[hi] * w
    seen = (frames[lo, :, 3] > 0) & (frames[hi, :, 3] > 0)
    out[..., 3] = np.where(seen, 1.0, 0.0)
    out[~seen, :3] = np.nan
    return grid, out


def place(frames: np.ndarray, distance: float = PLACE_M, facing_deg: float = 0.0,
          lateral: float = 0.0) -> np.ndarray:  # fmt: skip
    """Robot-frame frames (T, 17, 4) moved so the median pelvis is ``distance`` [m] ahead and
    ``lateral`` [m] to the left, the body turned ``facing_deg`` [deg] about the vertical through
    it (0: as recorded, facing the sensor; positive: counter-clockwise seen from above).
    Heights are kept."""
    out = np.array(frames, dtype=np.float64, copy=True)
    pelvis = 0.5 * (frames[:, Joint.LEFT_HIP, :2] + frames[:, Joint.RIGHT_HIP, :2])
    centre = np.nanmedian(pelvis, axis=0)
    c, s = np.cos(np.radians(facing_deg)), np.sin(np.radians(facing_deg))
    rel = frames[..., :2] - centre
    out[..., 0] = c * rel[..., 0] - s * rel[..., 1] + distance
    out[..., 1] = s * rel[..., 0] + c * rel[..., 1] + lateral
    return out


def fired_commands(recogniser: NeuralGestureRecogniser, frames: np.ndarray, track: int = 0,
                   gate: CommandGate | None = None,
                   command_map: dict[str, str] | None = None) -> list[tuple[float, str, str]]:  # fmt: skip
    """Stream 10 Hz frames (T, 17, 4) of one person through ``recogniser`` and the runtime's
    command gate; (time [s], gesture, command) of every command fired."""
    cmap = command_map if command_map is not None else default_command_map()
    flt = CommandGateFilter(gate or CommandGate(), cmap)
    recogniser.forget(track)
    out = []
    for k, frame in enumerate(frames):
        t = k / RATE_HZ
        ev = flt.update(track, recogniser.update(track, t, frame), t)
        if ev is not None:
            out.append((t, ev.gesture, ev.command))
    recogniser.forget(track)
    return out


def padded(frames: np.ndarray) -> np.ndarray:
    """``LEAD_IN_S`` of the first frame, the clip, ``TAIL_S`` of the last frame (10 Hz)."""
    lead, tail = round(LEAD_IN_S * RATE_HZ), round(TAIL_S * RATE_HZ)
    return np.concatenate([np.repeat(frames[:1], lead, 0), frames, np.repeat(frames[-1:], tail, 0)])


@dataclass(frozen=True)
class RealClip:
    """One real clip of one person on the 10 Hz grid, robot frame, placed (:func:`place`)."""

    source: str  # "utd_mhad" or "utkinect"
    action: str  # the dataset's action name
    label: str | None  # the vocabulary class, None for non-command motion
    subject: int
    frames: np.ndarray  # (T, 17, 4) at RATE_HZ

    @property
    def minutes(self) -> float:
        return len(self.frames) / RATE_HZ / 60.0


def utd_clips(root: str | os.PathLike[str] | None = None, subjects: tuple[int, ...] = EVAL_SUBJECTS,
              facing_deg: float = 0.0, distance: float = PLACE_M) -> list[RealClip]:  # fmt: skip
    """Every UTD-MHAD clip of ``subjects`` (all 27 actions), placed and on the 10 Hz grid."""
    out = []
    for a, s, _, path in utd_mhad_files(root):
        if s not in subjects:
            continue
        rec = load_utd_mhad(path)
        _, frames = resample_to(rec.times, rec.coco_robot())
        out.append(RealClip("utd_mhad", UTD_ACTIONS[a], UTD_VOCABULARY.get(a), s,
                            place(frames, distance, facing_deg)))  # fmt: skip
    return out


def utkinect_clips(root: str | os.PathLike[str] | None = None, facing_deg: float = 0.0,
                   distance: float = PLACE_M) -> list[RealClip]:  # fmt: skip
    """Each labelled action segment of every UTKinect recording as a clip (evaluation only),
    placed so the recording's median pelvis is ``distance`` ahead."""
    root = data_root(root)
    labels = load_utkinect_labels(root / "utkinect" / "joints" / "actionLabel_modified.txt")
    out = []
    for rec in utkinect_recordings(root):
        times, frames = resample_to(rec.times, rec.coco_robot())
        frames = place(frames, distance, facing_deg)
        subject = int(rec.name.split("_")[0].removeprefix("s"))
        for action, rng in labels.get(rec.name, {}).items():
            if rng is None:
                continue
            sel = (times >= rng[0] / UTKINECT_FPS) & (times <= rng[1] / UTKINECT_FPS)
            if sel.sum() >= 3:
                out.append(RealClip("utkinect", action, UTKINECT_VOCABULARY.get(action), subject, frames[sel]))
    return out


def command_figures(recogniser: NeuralGestureRecogniser, clips: Sequence[RealClip],
                    gate: CommandGate | None = None) -> dict[str, object]:  # fmt: skip
    """Issue-15 figures over ``clips`` (each streamed alone, :func:`padded`).

    ``commands``: per command class, clips and the shares whose own command fired, a wrong
    command fired, nothing fired. ``non_command``: per (source, action) the minutes, false
    commands and false commands per minute (by command); ``total``: all non-command motion
    (vocabulary idle classes such as walking count as non-command here: nothing may fire).
    """
    cmap = default_command_map()
    commands: dict[str, dict[str, float]] = {}
    non: dict[str, dict[str, object]] = {}
    for i, clip in enumerate(clips):
        fired = fired_commands(recogniser, padded(clip.frames), track=10_000 + i, gate=gate)
        if clip.label in cmap:
            row = commands.setdefault(clip.label, {"clips": 0, "fired": 0, "wrong": 0, "nothing": 0})
            gestures = {g for _, g, _ in fired}
            row["clips"] += 1
            row["fired"] += clip.label in gestures
            row["wrong"] += bool(gestures - {clip.label})
            row["nothing"] += not gestures
            continue
        key = f"{clip.source}: {clip.action}"
        row = non.setdefault(key, {"clips": 0, "minutes": 0.0, "false": 0, "by_command": {}})
        row["clips"] += 1  # type: ignore[operator]
        row["minutes"] += clip.minutes  # type: ignore[operator]
        row["false"] += len(fired)  # type: ignore[operator]
        for _, _, c in fired:
            row["by_command"][c] = row["by_command"].get(c, 0) + 1  # type: ignore[index,union-attr]
    for row in commands.values():
        n = max(row["clips"], 1)
        for k in ("fired", "wrong", "nothing"):
            row[k] = row[k] / n
    for r in non.values():
        r["per_min"] = float(r["false"]) / max(float(r["minutes"]), 1e-9)  # type: ignore[arg-type]
    totals = {src: _total([r for k, r in non.items() if k.startswith(f"{src}: ")])
              for src in sorted({c.source for c in clips})}  # fmt: skip
    return {"commands": commands, "non_command": non, "total": _total(list(non.values())), "by_source": totals}


def _total(rows: Sequence[dict[str, object]]) -> dict[str, object]:
    """Minutes, false commands, per minute, and false commands and per minute by command over ``rows``."""
    minutes = sum(float(r["minutes"]) for r in rows)  # type: ignore[arg-type]
    false = sum(int(r["false"]) for r in rows)  # type: ignore[call-overload]
    by_cmd: dict[str, int] = {}
    for r in rows:
        for c, n in r["by_command"].items():  # type: ignore[attr-defined]
            by_cmd[c] = by_cmd.get(c, 0) + n
    return {"minutes": minutes, "false": false, "per_min": false / max(minutes, 1e-9), "by_command": by_cmd,
            "by_command_per_min": {c: n / max(minutes, 1e-9) for c, n in sorted(by_cmd.items())}}  # fmt: skip
