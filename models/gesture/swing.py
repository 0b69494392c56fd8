"""The swing check: does a window's wave really swing side to side? (issue 15: open-set rejection)

Real people's one-arm movements -- a knock on a door, a swipe, a throw, drawing a circle --
were read by the network as the right-hand wave and fired ``navigate``, about once a minute.
A wave differs from all of them in one plain, measurable way: the hand goes side to side
across the body, and back, and across again. So a window may vote for a gesture whose
:class:`agribot.gestures.GestureSpec` names a ``swing`` arm only when that arm's wrist
reverses its sideways motion at least :data:`SWING_REVERSALS` times, each swing at least
``amplitude`` shoulder widths, over the last :data:`SWING_WINDOW_S` of motion -- longer than
the network's 1 s window, in which a slow wave shows one reversal only (the threshold is
calibrated on training subjects, :mod:`models.gesture.calibrate`; 0 switches the check off).

Geometry (robot frame, metres; :mod:`agribot.core.skeleton`): the sideways axis is the
horizontal shoulder line, right shoulder -> left shoulder, averaged over the window (depth
noise on one sample does not turn it); a wrist's sideways position is its offset from the
shoulders' midpoint along that axis, divided by the window's median shoulder width, so a
child's wave and a tall adult's are measured alike, and a body turned away from the robot
keeps its own sideways axis. The reversals are counted with a zig-zag of that threshold:
noise smaller than it never counts, one sweep across counts 0, across and back 1.

A wrist seen in fewer than :data:`MIN_WRIST_SEEN` of the samples cannot be checked (a hand
above the image close to the robot): its elbow is checked instead, with a threshold of its
own (calibrated as well; 0: not checked), and where that cannot be seen either the window
passes (``UNKNOWN``), the network's word alone decides, as before.

The emergency stop's both-hands wave names no swing arm: nothing makes stopping harder.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from agribot.core.skeleton import Joint
from agribot.gestures import GESTURES
from models.gesture.features import RATE_HZ, WINDOW_SAMPLES

SWING_REVERSALS = 2  # reversals of the sideways motion a wave window must show (across, back, across)
SWING_WINDOW_S = 1.5  # [s] the check looks at this much of the latest motion (a slow, 1 Hz wave shows 2 reversals)
SWING_SAMPLES = round(SWING_WINDOW_S * RATE_HZ)  # at the runtime's tick rate
MIN_WRIST_SEEN = 0.5  # share of the window's samples the wrist must be seen in to be checked
UNKNOWN = -1  # reversal count of a window whose wrist cannot be checked
_MIN_CONFIDENCE = 0.5
_SCALAR_ROWS = 8  # up to this many windows the zig-zag runs in plain Python (cheaper than numpy's overhead)
_WRIST = {"left": Joint.LEFT_WRIST, "right": Joint.RIGHT_WRIST}
_ELBOW = {"left": Joint.LEFT_ELBOW, "right": Joint.RIGHT_ELBOW}


def sideways(windows: np.ndarray, side: str, elbow: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The ``side`` ("left"/"right") wrist's (``elbow``: elbow's) sideways position [shoulder
    widths] per sample and whether it was seen: (N, T, 17, 4) -> (N, T) float (NaN unseen), (N, T) bool."""
    w = np.asarray(windows, dtype=np.float64)
    sl, sr = w[:, :, Joint.LEFT_SHOULDER, :2], w[:, :, Joint.RIGHT_SHOULDER, :2]
    line = sl - sr  # (N, T, 2)
    ok = np.isfinite(line).all(-1) & (w[:, :, Joint.LEFT_SHOULDER, 3] >= _MIN_CONFIDENCE) \
        & (w[:, :, Joint.RIGHT_SHOULDER, 3] >= _MIN_CONFIDENCE)  # fmt: skip
    n = ok.sum(axis=1)
    axis = np.where(ok[..., None], line, 0.0).sum(axis=1) / np.maximum(n, 1)[:, None]  # the window's shoulder line
    norms = np.sort(np.where(ok, np.hypot(line[..., 0], line[..., 1]), np.inf), axis=1)  # unseen last
    rows = np.arange(len(w))
    width = 0.5 * (norms[rows, np.maximum(n - 1, 0) // 2] + norms[rows, n // 2])  # median width [m]
    axis = axis / np.maximum(np.hypot(axis[:, 0], axis[:, 1]), 1e-6)[:, None]
    wrist = w[:, :, (_ELBOW if elbow else _WRIST)[side]]
    seen = (wrist[..., 3] >= _MIN_CONFIDENCE) & np.isfinite(wrist[..., :2]).all(-1) & ok & (n > 0)[:, None]
    rel = np.where(seen[..., None], wrist[..., :2] - 0.5 * (sl + sr), 0.0)
    u = (rel[..., 0] * axis[:, None, 0] + rel[..., 1] * axis[:, None, 1]) / np.clip(width, 0.05, 10.0)[:, None]
    return np.where(seen, u, np.nan), seen


def _reversals_row(u: list[float], amplitude: float) -> int:
    """:func:`reversals` of one row, in plain Python (the 10 Hz tick's one or few windows)."""
    count, direction = 0, 0
    lo = hi = ext = math.nan
    for x in u:
        if x != x:  # NaN: unseen sample
            continue
        if direction == 0:
            lo = x if not lo <= x else lo
            hi = x if not hi >= x else hi
            if x - lo >= amplitude:
                direction, ext = 1, x
            elif hi - x >= amplitude:
                direction, ext = -1, x
        elif direction > 0:
            ext = max(ext, x)
            if ext - x >= amplitude:
                count, direction, ext = count + 1, -1, x
        else:
            ext = min(ext, x)
            if x - ext >= amplitude:
                count, direction, ext = count + 1, 1, x
    return count


def reversals(u: np.ndarray, amplitude: float) -> np.ndarray:
    """Zig-zag reversals of each row of ``u`` (N, T) with threshold ``amplitude`` (same units):
    a reversal counts once the value has come back by at least ``amplitude`` from its last
    extreme. NaN samples are skipped. Returns (N,) int."""
    u = np.asarray(u, dtype=np.float64)
    if len(u) <= _SCALAR_ROWS:
        return np.array([_reversals_row(row, amplitude) for row in u.tolist()], dtype=int)
    n = len(u)
    count = np.zeros(n, dtype=int)
    direction = np.zeros(n)  # +1 rising, -1 falling, 0 not yet moved by the threshold
    lo = np.full(n, np.nan)
    hi = np.full(n, np.nan)
    ext = np.full(n, np.nan)
    for x in u.T:
        ok = np.isfinite(x)
        lo = np.where(ok & ~(lo <= x), x, lo)  # NaN-aware min/max of the undecided stretch
        hi = np.where(ok & ~(hi >= x), x, hi)
        start_up = ok & (direction == 0) & (x - lo >= amplitude)
        start_down = ok & (direction == 0) & (hi - x >= amplitude) & ~start_up
        up, down = ok & (direction > 0), ok & (direction < 0)
        ext = np.where(up, np.fmax(ext, x), np.where(down, np.fmin(ext, x), ext))
        flip_down = up & (ext - x >= amplitude)
        flip_up = down & (x - ext >= amplitude)
        count += flip_down | flip_up
        direction = np.where(start_up | flip_up, 1.0, np.where(start_down | flip_down, -1.0, direction))
        ext = np.where(start_up | start_down | flip_down | flip_up, x, ext)
    return count


def joint_counts(windows: np.ndarray, amplitude: float, elbow: bool = False) -> np.ndarray:
    """Reversals of the left and the right wrist (``elbow``: elbow) per window with threshold
    ``amplitude`` [shoulder widths]: (N, T, 17, 4) -> (N, 2) int (column 0 left, 1 right;
    :data:`UNKNOWN` where that joint is seen in fewer than :data:`MIN_WRIST_SEEN` of the samples)."""
    out = np.empty((len(windows), 2), dtype=int)
    for k, side in enumerate(("left", "right")):
        u, seen = sideways(windows, side, elbow)
        out[:, k] = np.where(seen.mean(axis=1) >= MIN_WRIST_SEEN, reversals(u, amplitude), UNKNOWN)
    return out


def swing_counts(windows: np.ndarray, amplitude: float, elbow_amplitude: float = 0.0) -> np.ndarray:
    """Reversals of the left and the right wrist per window: (N, T, 17, 4) -> (N, 2) int
    (column 0 left, 1 right; :data:`UNKNOWN` where that wrist cannot be checked).

    ``elbow_amplitude`` > 0: where a wrist cannot be checked (a hand raised above the image close
    to the robot), that arm's *elbow* is, with this threshold [shoulder widths]
    (:func:`with_elbows`)."""
    out = joint_counts(windows, amplitude)
    if elbow_amplitude > 0.0 and (out == UNKNOWN).any():
        rows = np.flatnonzero((out == UNKNOWN).any(axis=1))
        out[rows] = with_elbows(out[rows], joint_counts(windows[rows], elbow_amplitude, elbow=True))
    return out


def with_elbows(wrists: np.ndarray, elbows: np.ndarray) -> np.ndarray:
    """Wrist reversal counts (N, 2) with each :data:`UNKNOWN` replaced by that arm's elbow count
    (N, 2). A waving forearm rocks the elbow sideways too (UTD-MHAD training subjects s1-s5:
    every real wave's elbow reverses at least twice by 0.1 shoulder widths); a raised hand held
    still does not -- and with its wrist out of the image the network cannot tell the one from
    the other (a right-hand raise, no command, was read as the right-hand wave, ``navigate``).
    Still :data:`UNKNOWN` where the elbow cannot be checked either."""
    return np.where(wrists == UNKNOWN, elbows, wrists)


def swing_arms(classes: Sequence[str]) -> np.ndarray:
    """Per class the column of :func:`swing_counts` its swing check reads (0 left, 1 right), or
    -1 for a class without a swing arm. (C,) int."""
    col = {"left": 0, "right": 1}
    return np.array([col.get(GESTURES[c].swing, -1) if c in GESTURES else -1 for c in classes])


def allowed(counts: np.ndarray, arms: np.ndarray) -> np.ndarray:
    """Which classes each window may vote for: (N, 2) counts and (C,) arms -> (N, C) bool. A
    class without a swing arm is always allowed; one with it when its wrist reversed at least
    :data:`SWING_REVERSALS` times or could not be checked."""
    counts = np.asarray(counts)
    per = np.where(arms[None, :] >= 0, counts[:, np.maximum(arms, 0)], SWING_REVERSALS)
    return (per >= SWING_REVERSALS) | (per == UNKNOWN)


# ----------------------------------------------------------------------------- overhead wave

OVERHEAD_SEEN = 0.6  # share of the window's samples both wrists must be seen raised in
OVERHEAD_BELOW = 0.05  # [m] a wrist at most this far below the highest seen shoulder counts as raised
OVERHEAD_SWING_M = 0.06  # [m] reversal threshold of a raised wrist's sideways motion in the view plane
OVERHEAD_GLIMPSE = 0.3  # share of the window's samples a wrist flickering out of the image must be seen raised in


def overhead_wave(windows: np.ndarray) -> np.ndarray:
    """Whether each window shows both hands raised and waving although an arm is partly hidden.

    The network needs both shoulders and elbows, or one elbow hidden low behind foliage
    (:func:`models.gesture.features.arms_readable`); a bystander half hidden behind the locked
    worker shows one shoulder or one elbow, and his
    emergency stop was never read (issue 14: 9 of 35 missed on one set of evaluation missions).
    This rule reads such windows without them: both wrists seen at or above the highest seen
    shoulder (less :data:`OVERHEAD_BELOW`) in at least :data:`OVERHEAD_SEEN` of the samples, and
    one of them reversing its sideways motion -- horizontal, across the line of sight, so no
    shoulder line is needed -- at least :data:`SWING_REVERSALS` times by :data:`OVERHEAD_SWING_M`.
    A bystander at the image's side edge swings his outer hand in and out of the image (issue 14:
    4 of the 5 emergency stops missed on eval seeds 136090-136629, about 3 m away at 23-26°): a
    wrist *out of the image* (non-finite) on a sample counts as raised there when, in the last
    1 s, it is seen raised on at least :data:`OVERHEAD_GLIMPSE` of the samples and never seen below
    the raise line (a hanging arm of a one-hand wave is seen low, or never seen, and stays down).
    (N, T', 17, 4) robot frame -> (N,) bool. The hands must be up in the last
    :data:`~models.gesture.features.WINDOW_SAMPLES` samples (the network's 1 s window); the
    reversals are counted over all T' given, the recogniser passes :data:`SWING_SAMPLES` (1.5 s,
    as the swing check: a slow wave at 0.75 of the usual tempo reversed once in 1 s, and a
    bystander's emergency stop was missed, eval seed 124084). Raising both hands is the
    emergency stop's own movement (:attr:`agribot.gestures.GestureSpec.overhead`); nothing else
    of the vocabulary or the library keeps both hands up and waves one sideways.
    """
    w = np.asarray(windows, dtype=np.float64)
    sh = w[:, :, [Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER]]
    sh_seen = (sh[..., 3] >= _MIN_CONFIDENCE) & np.isfinite(sh[..., :3]).all(-1)
    top = np.where(sh_seen, sh[..., 2], -np.inf).max(axis=-1)  # (N, T) highest seen shoulder [m]
    wr = w[:, :, [Joint.LEFT_WRIST, Joint.RIGHT_WRIST]]  # (N, T, 2, 4)
    wr_seen = (wr[..., 3] >= _MIN_CONFIDENCE) & np.isfinite(wr[..., :3]).all(-1)
    raised = wr_seen & (np.where(wr_seen, wr[..., 2], -np.inf) >= top[..., None] - OVERHEAD_BELOW)
    last = raised[:, -WINDOW_SAMPLES:]  # (N, T, 2) the network's 1 s window
    low = (wr_seen & ~raised)[:, -WINDOW_SAMPLES:].any(axis=1)  # (N, 2) seen below the raise line
    glimpsed = (last.mean(axis=1) >= OVERHEAD_GLIMPSE) & ~low  # (N, 2) up whenever seen, often enough
    out = ~np.isfinite(wr[:, -WINDOW_SAMPLES:, :, :3]).all(-1)  # (N, T, 2) out of the image
    up = last | (out & glimpsed[:, None, :])
    both_up = up.all(axis=-1).mean(axis=1) >= OVERHEAD_SEEN  # (N,)
    if not both_up.any():
        return both_up
    xy = np.where(wr_seen[..., None], wr[..., :2], 0.0)
    n = np.maximum(wr_seen.sum(axis=(1, 2)), 1)
    centre = xy.sum(axis=(1, 2)) / n[:, None]  # (N, 2) where the hands are, robot frame
    across = np.stack([-centre[:, 1], centre[:, 0]], -1) / np.maximum(np.hypot(*centre.T), 1e-6)[:, None]
    swung = np.zeros(len(w), dtype=bool)
    for k in range(2):
        u = np.where(raised[:, :, k], wr[:, :, k, 0] * across[:, None, 0] + wr[:, :, k, 1] * across[:, None, 1], np.nan)
        swung |= reversals(u, OVERHEAD_SWING_M) >= SWING_REVERSALS
    return both_up & swung


def overhead_class(classes: Sequence[str]) -> int | None:
    """Index of the class read by :func:`overhead_wave` (the registered gesture with
    ``overhead=True``), or None."""
    found = [i for i, c in enumerate(classes) if c in GESTURES and GESTURES[c].overhead]
    return found[0] if found else None
