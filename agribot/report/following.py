"""Seed 000 Table IV from mission runs, and ``agribot eval following`` over the trial set.

Per harvesting posture, on the frames where the robot follows the locked worker:
harvest misrecognition rate (harvest frames recognised as near), harvest following failure
(those frames where the distance also dropped by more than 0.5 m), transition
misrecognition rate (harvest -> transition -> loading events never recognised as near)
and transition following failure (not recognised 0.5 s after loading began). The rate
definitions live in :mod:`models.activity.metrics` (numpy only).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agribot.core.vocabulary import following_modes
from agribot.report.recorder import Recorder
from models.activity.metrics import (
    harvest_following_failure_rate,
    harvest_misrecognition_rate,
    transition_following_failure_rate,
    transition_misrecognition_rate,
)

TRIALS_DIR = Path(__file__).resolve().parents[2] / "missions" / "harvest_trials"
POSTURES = ("standing", "semi_squat", "crouch")
RATES = ("harvest_misrecognition", "harvest_following_failure",
         "transition_misrecognition", "transition_following_failure")  # fmt: skip


def _posture_of_frames(true: list[str]) -> list[str | None]:
    """The harvesting posture each frame belongs to: its own, or the last one harvested."""
    out: list[str | None] = []
    last: str | None = None
    for lab in true:
        if lab.startswith("harvest_"):
            last = lab.removeprefix("harvest_")
        out.append(last)
    return out


def table_iv_counts(rec: Recorder) -> dict[str, dict[str, float]]:
    """Counts behind Table IV per posture for one run (so trials can be pooled).

    Returns, per posture, the numbers of harvest frames, misrecognised harvest frames,
    following failures, events, missed events and late events.
    """
    s = rec.series
    following = following_modes()
    follow = np.array([m in following for m in s.mode]) & np.array([bool(w) for w in s.locked_worker])
    t = s.t[follow]
    true = [a for a, f in zip(s.activity_true, follow, strict=True) if f]
    seen = [a for a, f in zip(s.activity_seen, follow, strict=True) if f]
    dist = s.distance[follow]
    postures = _posture_of_frames(true)
    out: dict[str, dict[str, float]] = {}
    starts = [t[i] for i in range(1, len(true)) if true[i] == "loading" and true[i - 1] != "loading"]
    for posture in POSTURES:
        sel = np.array([p == posture for p in postures])
        if not sel.any():
            continue
        tr = [x for x, k in zip(true, sel, strict=True) if k]
        pr = [x for x, k in zip(seen, sel, strict=True) if k]
        ts, ds = t[sel], dist[sel]
        harvest = sum(x.startswith("harvest_") for x in tr)
        # Only the harvest frames count for the harvest rates; transition/loading frames of
        # the same posture feed the event rates.
        h_true = [x if x.startswith("harvest_") else "harvest_standing" for x in tr]
        h_keep = np.array([x.startswith("harvest_") for x in tr])
        mis = harvest_misrecognition_rate(np.array(h_true)[h_keep], np.array(pr, dtype=object)[h_keep])
        fail = harvest_following_failure_rate(h_true, [p if k else "harvest_standing" for p, k in
                                                       zip(pr, h_keep, strict=True)], ds)  # fmt: skip
        ev_starts = [x for x in starts if ts[0] <= x <= ts[-1]]
        n_ev = len(ev_starts)
        missed = transition_misrecognition_rate(tr, pr, ts, ev_starts) if n_ev else math.nan
        late = transition_following_failure_rate(tr, pr, ts, ev_starts) if n_ev else math.nan
        out[posture] = {
            "harvest_frames": harvest,
            "harvest_misrecognised": mis * harvest if harvest else 0.0,
            "harvest_following_failures": fail * len(tr) if len(tr) else 0.0,
            "events": n_ev,
            "events_missed": missed * n_ev if n_ev else 0.0,
            "events_late": late * n_ev if n_ev else 0.0,
        }
    return out


def pool(counts: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """Table IV rates [%] per posture, pooled over runs."""
    table: dict[str, dict[str, float]] = {}
    for posture in POSTURES:
        rows = [c[posture] for c in counts if posture in c]
        if not rows:
            continue
        h = sum(r["harvest_frames"] for r in rows)
        e = sum(r["events"] for r in rows)

        def pct(num: float, den: float) -> float:
            return 100.0 * num / den if den else math.nan

        table[posture] = {
            "harvest_misrecognition": pct(sum(r["harvest_misrecognised"] for r in rows), h),
            "harvest_following_failure": pct(sum(r["harvest_following_failures"] for r in rows), h),
            "transition_misrecognition": pct(sum(r["events_missed"] for r in rows), e),
            "transition_following_failure": pct(sum(r["events_late"] for r in rows), e),
            "harvest_frames": h,
            "trials": e,
        }
    return table
