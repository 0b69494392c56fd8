"""Recognition and following metrics of seed 000 §IV on per-frame arrays.

Every function takes per-frame arrays of equal length T: ``true`` and ``pred`` activity
labels (strings, or anything :func:`near_mask` accepts), ``times`` [s], optionally the
robot-worker ``distance`` [m] and loading start times [s]. Seed 000 evaluates the recogniser
as the binary far/near decision that sets the following distance (§IV-A: "evaluation ...
was conducted as a binary classification based on the target following distance"), so
"recognised as loading" below means recognised as any near label (transition or loading,
Eq 15), and harvesting means any far label.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from agribot.core.vocabulary import NEAR_ACTIVITIES

FOLLOWING_CHANGE = 0.5  # [m] seed 000 §IV-C: a distance change that disturbs the worker
TRANSITION_GRACE = 0.5  # [s] seed 000 §IV-C: recognised at most this long after loading starts


def near_mask(labels: Iterable[str], near: frozenset[str] = NEAR_ACTIVITIES) -> np.ndarray:
    """True where a label asks for the near following distance (Eq 15). Shape: (T,) bool."""
    return np.array([str(x) in near for x in labels], dtype=bool)


def frame_accuracy(true: Iterable[str], pred: Iterable[str]) -> float:
    """Binary far/near frame accuracy (Table I "Accuracy"): share of frames decided right."""
    t, p = near_mask(true), near_mask(pred)
    if t.size == 0:
        raise ValueError("no frames to score")
    return float((t == p).mean())


def loading_accuracy(true: Iterable[str], pred: Iterable[str]) -> float:
    """Table I "Loading accuracy": share of true loading frames recognised as near.

    NaN when there are no loading frames.
    """
    true = np.asarray(list(true), dtype=object)
    p = near_mask(pred)
    loading = true == "loading"
    return float(p[loading].mean()) if loading.any() else float("nan")


def transition_onsets(true: Iterable[str]) -> np.ndarray:
    """Frame indices where a transition starts (previous frame not a transition). (M,) int."""
    true = np.asarray(list(true), dtype=object)
    is_tr = true == "transition"
    prev = np.concatenate([[False], is_tr[:-1]])
    return np.flatnonzero(is_tr & ~prev)


def _near_episode_end(true_near: np.ndarray, start: int) -> int:
    """First frame index at or after ``start`` where the truth is far again (or T)."""
    after = np.flatnonzero(~true_near[start:])
    return start + int(after[0]) if after.size else len(true_near)


def recognition_delays(true: Iterable[str], pred: Iterable[str], times: np.ndarray) -> np.ndarray:
    """Table I recognition delay [s] per transition: onset -> first frame recognised near.

    For every transition onset (harvest -> transition), the time from the onset to the first
    frame at or after it that the recogniser calls near, searched until the worker's near
    episode (transition + loading) ends. A transition never recognised in that episode
    gives NaN (count those as misses). Shape: (M,).
    """
    true = list(true)
    times = np.asarray(times, dtype=float)
    t_near, p_near = near_mask(true), near_mask(pred)
    out = []
    for start in transition_onsets(true):
        end = _near_episode_end(t_near, int(start))
        hits = np.flatnonzero(p_near[start:end])
        out.append(times[start + hits[0]] - times[start] if hits.size else np.nan)
    return np.asarray(out, dtype=float)


def transition_times(true: Iterable[str], times: np.ndarray) -> np.ndarray:
    """Duration [s] of each transition segment (Table I/III "transition time"). Shape: (M,).

    Measured from the onset frame to the first following non-transition frame.
    """
    true = np.asarray(list(true), dtype=object)
    times = np.asarray(times, dtype=float)
    out = []
    for start in transition_onsets(true):
        after = np.flatnonzero(true[start:] != "transition")
        end = start + int(after[0]) if after.size else len(true) - 1
        out.append(times[end] - times[start])
    return np.asarray(out, dtype=float)


def harvest_misrecognition_rate(true: Iterable[str], pred: Iterable[str]) -> float:
    """Table IV: share of harvesting frames (truth far) recognised as loading (near)."""
    t, p = near_mask(true), near_mask(pred)
    far = ~t
    return float(p[far].mean()) if far.any() else float("nan")


def harvest_following_failure_rate(
    true: Iterable[str],
    pred: Iterable[str],
    distance: np.ndarray,
    change: float = FOLLOWING_CHANGE,
) -> float:
    """Table IV: share of harvesting frames misrecognised as near *and* followed too close.

    A misrecognised frame counts when the robot-worker ``distance`` [m] has dropped by more
    than ``change`` (0.5 m, seed 000 §IV-C) below the distance at the start of that
    misrecognition episode (the last harvest frame before the false near run, or the run's
    first frame when the recording starts in it).
    """
    t, p = near_mask(true), near_mask(pred)
    distance = np.asarray(distance, dtype=float)
    far = ~t
    if not far.any():
        return float("nan")
    wrong = far & p
    failures = 0
    ref = distance[0]
    for k in range(len(t)):
        if not wrong[k]:
            ref = distance[k]
        elif ref - distance[k] > change:
            failures += 1
    return failures / int(far.sum())


def _event_windows(true: list[str], times: np.ndarray, loading_starts: Iterable[float]) -> list[tuple[int, int, int]]:
    """(event start, loading start, event end) frame indices for each loading start time."""
    arr = np.asarray(true, dtype=object)
    t_near = near_mask(true)
    out = []
    for ts in loading_starts:
        k = int(np.searchsorted(times, ts - 1e-9))
        k = min(k, len(times) - 1)
        start = k
        while start > 0 and arr[start - 1] == "transition":
            start -= 1
        out.append((start, k, _near_episode_end(t_near, k)))
    return out


def transition_misrecognition_rate(
    true: Iterable[str],
    pred: Iterable[str],
    times: np.ndarray,
    loading_starts: Iterable[float],
) -> float:
    """Table IV: share of harvest -> transition -> loading events never recognised.

    An event spans its transition (the frames labelled "transition" just before the loading
    start) and its loading; it is misrecognised when no frame in it is recognised as near.
    """
    true = list(true)
    times = np.asarray(times, dtype=float)
    p = near_mask(pred)
    events = _event_windows(true, times, loading_starts)
    if not events:
        return float("nan")
    missed = [not p[s:e].any() for s, _, e in events]
    return float(np.mean(missed))


def transition_following_failure_rate(
    true: Iterable[str],
    pred: Iterable[str],
    times: np.ndarray,
    loading_starts: Iterable[float],
    grace: float = TRANSITION_GRACE,
) -> float:
    """Table IV: share of events not recognised as near within ``grace`` [s] of loading start.

    Failure when no frame from the event's transition onset up to loading start + 0.5 s
    (seed 000 §IV-C) is recognised as near.
    """
    true = list(true)
    times = np.asarray(times, dtype=float)
    p = near_mask(pred)
    events = _event_windows(true, times, loading_starts)
    if not events:
        return float("nan")
    fails = []
    for s, k, _ in events:
        upto = int(np.searchsorted(times, times[k] + grace + 1e-9, side="right"))
        fails.append(not p[s:upto].any())
    return float(np.mean(fails))
