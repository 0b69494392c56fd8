"""Did the robot do what the worker meant? Closed-loop intent and ride figures of one run.

Every figure is scored per tick against the simulator's ground truth (the recorder's series),
in follow mode unless said otherwise (issue: the closed-loop behaviour benchmark):

- ``near_goal_loading``: share of true-loading ticks with the near distance goal (seed 000
  Eq 15), not counting the first ``RECOGNITION_BUDGET`` seconds after her transition began;
- ``far_goal_harvest``: share of true-harvesting ticks with the far goal (the first
  ``RECOGNITION_BUDGET`` seconds after she turns back to the crop not counted);
- ``wrong_near``: share of standing/walking ticks with the near goal (the same budget after a
  near episode ends);
- ``away_from_still``: ticks on which the robot reverses (v < -``REVERSING``) while she loads or
  harvests and stands still (hip speed < ``STILL``), split into ``loading`` (transition/loading:
  backing away from a worker who puts crates on it) and ``harvest`` (the robot backing off to
  the far goal once she is picking again right beside it);
- ``standoff_error``: |true distance - Eq 15's goal for her true activity| [m] while loading
  and while harvesting, after the budget: median and p95;
- ride: ``accel_reversals_per_s`` (sign changes of the commanded acceleration beyond
  ``ACCEL_NOISE``), ``rms_jerk`` [m/s^3], ``mean_dv`` [m/s per tick], ``max_accel`` [m/s^2]
  (against the robot's limit), ``reversing_still`` (reversing ticks with her still, any activity),
  ``accel_steps``: ticks whose speed step exceeds the acceleration limit (by more than
  ``STEP_TOLERANCE``), and ``accel_steps_by``: the same by cause -- the safety governor's rule
  that cut the command on that tick (numbers stripped: "target lost", "gap # m: approach
  limited to # m", ...), else the governor ceiling that cut the smoothed command below its
  ramp ("ceiling: near-people cap", "ceiling: braking envelope", either with ", someone newly
  inside the near radius" or ", someone newly seen": :meth:`agribot.stack.RobotStack.ceiling_cut`),
  or ``"smoothed"`` for the smoother's own ramp;
- gestures: every true command gesture the robot was meant to obey (a lock while nobody is
  locked, any other command from the locked worker, anyone's emergency stop; none while the
  stop is latched):
  ``obeyed_3s`` share obeyed within 3 s of its start (``by_command``: per command, also of the
  attempts whose arms the image held, ``share_in_view``: :attr:`Recorder.arms_in_view`),
  ``wrong_commands`` per attempt, and
  ``false_commands_per_10min``: commands obeyed with no such gesture in the 3 s before;
- lock: ``lock_drops`` (the lock lost while she was within the camera's range) per hour of
  locked time, ``locked_splits`` (she came back on another track), ``locked_splits_healed`` (on a
  young track the tracker merged back into hers, the lock never leaving it: not a split).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from typing import Any

import numpy as np

from agribot.core.vocabulary import NEAR_ACTIVITIES, command_spec, following_modes, mode_spec
from agribot.report.recorder import Recorder

RECOGNITION_BUDGET = 1.0  # [s] after a change of true activity before the goal is judged
STILL = 0.15  # [m/s] hip speed below which the worker counts as standing still
REVERSING = 0.05  # [m/s] robot speed below -this counts as reversing
ACCEL_NOISE = 0.05  # [m/s^2] accelerations smaller than this are not counted as reversals
OBEY_WINDOW = 3.0  # [s] a command gesture must be obeyed within this of its start
STEP_TOLERANCE = 0.01  # [m/s^2] a speed step counts as beyond the acceleration limit above limit + this


def _share(mask: np.ndarray, of: np.ndarray) -> dict[str, float | int | None]:
    n = int(of.sum())
    return {"share": float((mask & of).sum() / n) if n else None, "n": n}


def _since_change(labels: np.ndarray, t: np.ndarray, group: Any) -> np.ndarray:
    """Seconds since ``group(label)`` last changed value, per tick."""
    out = np.zeros(len(t))
    start, prev = t[0] if len(t) else 0.0, None
    for i, lab in enumerate(labels):
        g = group(lab)
        if g != prev:
            start, prev = t[i], g
        out[i] = t[i] - start
    return out


def worker_speed(rec: Recorder) -> np.ndarray:
    """The locked worker's true hip speed [m/s] per tick (NaN when nobody is locked)."""
    s = rec.series
    speed = np.full(len(s.t), np.nan)
    for wid, track in s.workers.items():
        xy = np.asarray(track, dtype=float)
        if len(xy) < 2:
            continue
        v = np.r_[0.0, np.hypot(*np.diff(xy, axis=0).T) / np.maximum(np.diff(s.t), 1e-6)]
        mine = np.asarray(s.locked_worker) == wid
        speed[mine] = v[mine]
    return speed


def _quantiles(x: np.ndarray) -> dict[str, float | int | None]:
    if len(x) == 0:
        return {"median": None, "p95": None, "n": 0}
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)), "n": len(x)}


def goal_figures(rec: Recorder) -> dict[str, Any]:
    """Near/far goal shares, moving away from a still worker, and the stand-off errors."""
    s, m = rec.series, rec.mission
    t, act = s.t, np.asarray(s.activity_true)
    follow = np.isin(np.asarray(s.mode), list(following_modes())) & np.isfinite(s.d_goal)
    near_d = m.following.near_offset + m.robot.length / 2.0
    far_d = m.following.far_offset + m.robot.length / 2.0
    is_near_goal = follow & (s.d_goal < (near_d + far_d) / 2.0)
    near_act = np.isin(act, list(NEAR_ACTIVITIES))
    harvest = np.char.startswith(act.astype(str), "harvest_") if len(act) else np.zeros(0, bool)
    settled = _since_change(act, t, lambda a: (a in NEAR_ACTIVITIES, str(a).startswith("harvest_"))) \
        >= RECOGNITION_BUDGET  # fmt: skip
    loading = follow & (act == "loading") & settled
    harvesting = follow & harvest & settled
    other = follow & ~near_act & ~harvest & (act != "") & settled
    speed = worker_speed(rec)
    still = np.nan_to_num(speed, nan=np.inf) < STILL
    reversing = s.v < -REVERSING
    working_still = follow & (near_act | harvest) & still
    true_goal = np.where(near_act, near_d, far_d)
    err = np.abs(s.distance - true_goal)
    return {
        "near_goal_loading": _share(is_near_goal, loading),
        "far_goal_harvest": _share(follow & ~is_near_goal, harvesting),
        "wrong_near": _share(is_near_goal, other),
        "away_from_still": {"ticks": int((working_still & reversing).sum()), "of": int(working_still.sum()),
                            "loading": int((working_still & reversing & near_act).sum()),
                            "harvest": int((working_still & reversing & harvest).sum())},
        "standoff_error_m": {"loading": _quantiles(err[loading & np.isfinite(err)]),
                             "harvest": _quantiles(err[harvesting & np.isfinite(err)])},
    }  # fmt: skip


def rule_kind(rule: str) -> str:
    """The kind of a governor rule, its numbers stripped ("gap 0.39 m: ..." -> "gap # m: ...");
    ``"smoothed"`` for no rule (the smoother's own ramp went through)."""
    return re.sub(r"-?\d+(\.\d+)?", "#", rule) if rule else "smoothed"


def ride_figures(rec: Recorder) -> dict[str, Any]:
    """How smooth the ride is in follow mode: acceleration reversals, jerk, speed steps."""
    s, m = rec.series, rec.mission
    follow = np.isin(np.asarray(s.mode), list(following_modes()))
    speed = worker_speed(rec)
    still = np.nan_to_num(speed, nan=np.inf) < STILL
    reversing_still = int((follow & still & (s.v < -REVERSING)).sum())
    out: dict[str, Any] = {"follow_s": float(follow.sum() * m.tick), "reversing_still": reversing_still}
    # consecutive follow ticks only: a mode change is not a ride step
    pair = follow[1:] & follow[:-1]
    dt = np.maximum(np.diff(s.t), 1e-6)
    dv = np.diff(s.v)
    acc = dv / dt
    if not pair.any():
        return out | {"accel_reversals_per_s": None, "rms_jerk": None, "mean_dv": None, "max_accel": None,
                      "accel_steps": 0, "accel_steps_by": {}}  # fmt: skip
    a = acc[pair]
    signs = np.sign(np.where(np.abs(a) > ACCEL_NOISE, a, 0.0))
    nz = signs[signs != 0]
    reversals = int((nz[1:] != nz[:-1]).sum()) if len(nz) > 1 else 0
    triple = pair[1:] & pair[:-1]
    jerk = np.diff(acc) / dt[1:]
    beyond = np.flatnonzero(pair & (np.abs(acc) > m.robot.max_accel + STEP_TOLERANCE))
    governed = np.asarray(s.governed, dtype=str) if len(s.governed) == len(s.t) else np.full(len(s.t), "")
    causes = Counter(rule_kind(governed[i + 1]) for i in beyond)
    return out | {
        "accel_steps": len(beyond),
        "accel_steps_by": dict(sorted(causes.items())),
        "accel_reversals_per_s": reversals / max(out["follow_s"], 1e-9),
        "rms_jerk": float(np.sqrt(np.mean(jerk[triple] ** 2))) if triple.any() else None,
        "mean_dv": float(np.mean(np.abs(dv[pair]))),
        "max_accel": float(np.max(np.abs(a))),
        "accel_limit": m.robot.max_accel,
    }


def gesture_figures(rec: Recorder) -> dict[str, Any]:
    """Command gestures obeyed within ``OBEY_WINDOW``, wrong commands, false commands."""
    s, m = rec.series, rec.mission
    cmap = m.command_map()
    accepted = [e for e in rec.events if e["type"] == "command_accepted"]
    t = s.t

    def at(time: float) -> int:
        return int(min(max(np.searchsorted(t, time - 1e-6) - 1, 0), len(t) - 1)) if len(t) else 0

    per: dict[str, dict[str, int]] = {}
    attempts = obeyed = wrong = 0
    explained: set[int] = set()
    for worker, gesture, onset, _end in rec.gesture_episodes:
        command = cmap.get(gesture)
        if command is None or not len(t):
            continue
        i = at(onset)
        locked, mode = s.locked_worker[i], s.mode[i]
        # Who may give it (the registry's word): anyone's (emergency stop) is always meant; a
        # whoever-waves command (lock) only while nobody is locked (from the locked worker herself
        # it changes nothing); any other only from the locked worker.
        giver = command_spec(command).given_by
        meant = not mode_spec(mode).latched and (
            giver == "anyone" or (locked == "" if giver == "whoever_waves" else locked == worker))
        window = [k for k, e in enumerate(accepted)
                  if e["worker"] == worker and onset - 0.05 <= e["t"] <= onset + OBEY_WINDOW]
        explained.update(window)
        if not meant:
            continue
        attempts += 1
        seen = rec.arms_in_view.get((worker, onset), True)
        row = per.setdefault(command, {"attempts": 0, "obeyed": 0, "in_view": 0, "obeyed_in_view": 0})
        row["attempts"] += 1
        row["in_view"] += int(seen)
        if any(accepted[k]["command"] == command for k in window):
            obeyed += 1
            row["obeyed"] += 1
            row["obeyed_in_view"] += int(seen)
        elif any(accepted[k]["command"] != command for k in window):
            wrong += 1
    false = sum(k not in explained for k in range(len(accepted)))
    minutes = m.duration / 60.0
    return {
        "attempts": attempts,
        "obeyed_3s": obeyed / attempts if attempts else None,
        "by_command": {c: {**r, "share": r["obeyed"] / r["attempts"],
                           "share_in_view": r["obeyed_in_view"] / r["in_view"] if r["in_view"] else None}
                       for c, r in sorted(per.items())},
        "wrong_commands": wrong / attempts if attempts else None,
        "false_commands": false,
        "false_commands_per_10min": false / minutes * 10.0 if minutes > 0 else None,
    }


def lock_figures(rec: Recorder) -> dict[str, Any]:
    """Locks lost while the worker was within the camera's range, per hour locked; track splits."""
    s, m = rec.series, rec.mission
    locked_s = float((np.asarray(s.locked_worker) != "").sum() * m.tick)
    rng = m.robot.camera.max_range
    drops = 0
    for e in rec.events:
        if e["type"] == "lock_released" and "lost" in e["why"]:
            i = int(min(np.searchsorted(s.t, e["t"] - 1e-6), len(s.t) - 1))
            j = max(i - 1, 0)
            if math.isfinite(s.distance[j]) and s.distance[j] < rng:
                drops += 1
    return {"locked_s": locked_s, "lock_drops": drops,
            "lock_drops_per_h": drops / locked_s * 3600.0 if locked_s > 0 else None,
            "locked_splits": rec.locked_splits, "locked_splits_healed": rec.locked_splits_healed,
            "identity_switches": rec.identity_switches}  # fmt: skip


def intent_metrics(rec: Recorder) -> dict[str, Any]:
    """Every closed-loop figure of one finished run (metrics.json ``intent``)."""
    return {"goal": goal_figures(rec), "ride": ride_figures(rec), "gestures": gesture_figures(rec),
            "lock": lock_figures(rec)}  # fmt: skip
