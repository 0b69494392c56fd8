"""Run metrics and the checks of a mission's ``expect:`` list."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agribot import mission as ms
from agribot.report.following import pool, table_iv_counts
from agribot.report.intent import goal_figures, intent_metrics, lock_figures
from agribot.report.navigation import navigation_metrics
from agribot.report.recorder import Recorder


@dataclass(frozen=True)
class Check:
    """One expectation's outcome."""

    name: str
    passed: bool
    detail: str


def _at(rec: Recorder, t: float) -> int:
    return int(min(np.searchsorted(rec.series.t, t - 1e-6), len(rec.series.t) - 1))


def reached_time(rec: Recorder, xy: tuple[float, float], tolerance: float) -> float | None:
    """First time [s] the robot's true centre came within ``tolerance`` [m] of ``xy``."""
    s = rec.series
    d = np.hypot(s.x - xy[0], s.y - xy[1])
    hit = np.nonzero(d <= tolerance)[0]
    return float(s.t[hit[0]]) if len(hit) else None


def follow_errors(rec: Recorder, settle: float) -> dict[str, dict[str, float]]:
    """RMS of (true distance - d_goal) [m] per true activity while following, after settling.

    Ticks within ``settle`` seconds of entering follow, of a change of the distance goal or
    of a change of the worker's activity are excluded: the controller is still converging
    there (seed 000 Fig. 8).
    """
    s = rec.series
    following = np.isfinite(s.d_goal) & np.isfinite(s.distance)
    last_change = -math.inf
    keep = np.zeros(len(s.t), dtype=bool)
    prev_goal, prev_act = math.nan, ""
    for i in range(len(s.t)):
        if not following[i]:
            prev_goal = math.nan
            continue
        if not math.isclose(s.d_goal[i], prev_goal) or s.activity_true[i] != prev_act:
            last_change = s.t[i]
        prev_goal, prev_act = s.d_goal[i], s.activity_true[i]
        keep[i] = s.t[i] - last_change >= settle
    out: dict[str, dict[str, float]] = {}
    acts = np.asarray(s.activity_true)
    for act in sorted(set(acts[keep])):
        sel = keep & (acts == act)
        err = s.distance[sel] - s.d_goal[sel]
        out[act] = {"rms": float(np.sqrt(np.mean(err**2))), "mean": float(err.mean()),
                    "n": int(sel.sum())}  # fmt: skip
    return out


def metrics(rec: Recorder) -> dict[str, Any]:
    """The figures written to ``metrics.json``."""
    s, m = rec.series, rec.mission
    ev = rec.events
    modes = [e for e in ev if e["type"] == "mode_change"]
    time_in: dict[str, float] = {}
    for mode in s.mode:
        time_in[mode] = time_in.get(mode, 0.0) + m.tick
    sites = {**rec.sim.sites}
    reached = {name: reached_time(rec, xy, m.navigation.arrival_tolerance + 0.1) for name, xy in sites.items()}
    return {
        "mission": m.name,
        "seed": m.seed,
        "duration_s": m.duration,
        "ticks": len(s.t),
        "mode_changes": len(modes),
        "time_in_mode_s": {k: round(v, 3) for k, v in time_in.items()},
        "commands_accepted": sum(e["type"] == "command_accepted" for e in ev),
        "commands_ignored": sum(e["type"] == "command_ignored" for e in ev),
        "accepted_from_others": rec.accepted_from_others,
        "safety_interventions": sum(e["type"] == "safety" for e in ev),
        "collisions": sum(e["type"] == "collision" for e in ev),
        "collisions_robot_still": sum(e["type"] == "collision" and e.get("robot_still", False) for e in ev),
        "identity_switches": rec.identity_switches,
        "locked_switches": rec.locked_switches,
        "followed_workers": sorted({w for w in rec.series.followed if w}),
        "invariant_violations": _violations(ev),
        "command_latency_s": {"mean": float(np.mean(rec.command_latencies)) if rec.command_latencies else None,
                              "max": float(np.max(rec.command_latencies)) if rec.command_latencies else None,
                              "n": len(rec.command_latencies)},
        "min_gap_m": float(np.min(s.min_gap)) if len(s.min_gap) else math.inf,
        "min_clearance_m": float(np.min(s.clearance)) if len(s.clearance) else math.inf,
        "max_speed_mps": float(np.max(np.abs(s.v))) if len(s.v) else 0.0,
        "site_reached_s": reached,
        "follow_distance_error": follow_errors(rec, 3.0),
        "navigation": navigation_metrics(rec),
        "table_iv": pool([table_iv_counts(rec)]),
        "intent": intent_metrics(rec),
        "wall_time_s": rec.wall_time,
        "real_time_factor": (m.duration / rec.wall_time) if rec.wall_time > 0 else None,
    }


def _violations(events: list[dict[str, Any]]) -> dict[str, int]:
    """Ticks on which each safety invariant was broken."""
    from agribot.control.monitor import INVARIANTS

    counts = dict.fromkeys(INVARIANTS, 0)
    for e in events:
        if e["type"] == "violation":
            for name in e["invariants"]:
                counts[name] += 1
    return counts


def check(rec: Recorder, exp: Any) -> Check:
    """Evaluate one expectation against a finished run."""
    s, m = rec.series, rec.mission
    if isinstance(exp, ms.ExpectMode):
        got = s.mode[_at(rec, exp.at)]
        return Check(f"mode {exp.mode} at {exp.at:g} s", got == exp.mode, f"mode was {got}")
    if isinstance(exp, ms.ExpectLocked):
        got = s.locked_worker[_at(rec, exp.at)] or None
        return Check(f"locked {exp.locked} at {exp.at:g} s", got == exp.locked, f"locked: {got}")
    if isinstance(exp, ms.ExpectReached):
        if exp.reached == "nav_start":
            xy = rec.nav_start
            if xy is None:
                return Check(f"reached nav_start within {exp.within:g} s", False, "navigation never started")
            first = next((e["t"] for e in rec.events if e["type"] == "mode_change" and e["to"] == "return"), 0.0)
            d = np.hypot(s.x - xy[0], s.y - xy[1])
            hit = np.nonzero((d <= m.navigation.arrival_tolerance + 0.1) & (s.t > first))[0]
            when = float(s.t[hit[0]]) if len(hit) and first > 0 else None
        else:
            when = reached_time(rec, rec.sim.sites[exp.reached], m.navigation.arrival_tolerance + 0.1)
        ok = when is not None and when <= exp.within
        detail = f"reached at {when:.1f} s" if when is not None else "never reached"
        return Check(f"reached {exp.reached} within {exp.within:g} s", ok, detail)
    if isinstance(exp, ms.ExpectMinGap):
        got = float(np.min(s.min_gap)) if len(s.min_gap) else math.inf
        return Check(f"min gap >= {exp.min_gap:g} m", got >= exp.min_gap, f"min gap {got:.2f} m")
    if isinstance(exp, ms.ExpectIgnored):
        n = rec.accepted_from_others
        ok = (n == 0) == exp.ignored_commands_from_others
        return Check("no command obeyed from anyone but the locked worker", ok,
                     f"{n} obeyed from others")  # fmt: skip
    if isinstance(exp, ms.ExpectFollowError):
        errs = follow_errors(rec, exp.settle)
        worst = max(errs.items(), key=lambda kv: kv[1]["rms"], default=None)
        ok = worst is not None and worst[1]["rms"] <= exp.follow_distance_rms
        detail = ", ".join(f"{k} {v['rms']:.3f}" for k, v in errs.items()) or "never followed"
        return Check(f"follow distance RMS <= {exp.follow_distance_rms:g} m per activity", ok, detail)
    if isinstance(exp, ms.ExpectNoCollision):
        n = sum(e["type"] == "collision" for e in rec.events)
        return Check("no collision", (n == 0) == exp.no_collision, f"{n} collisions")
    if isinstance(exp, ms.ExpectIdentitySwitches):
        n = rec.identity_switches
        return Check(f"identity switches <= {exp.identity_switches}", n <= exp.identity_switches,
                     f"{n} switches ({rec.locked_switches} of the locked track)")  # fmt: skip
    if isinstance(exp, ms.ExpectFollowedOnly):
        who = sorted({w for w in s.followed if w})
        ok = who == [exp.followed_only]
        return Check(f"followed only {exp.followed_only}", ok, f"followed: {', '.join(who) or 'nobody'}")
    if isinstance(exp, ms.ExpectNearGoalLoading):
        g = goal_figures(rec)["near_goal_loading"]
        ok = g["share"] is not None and g["share"] >= exp.near_goal_loading
        got = f"{g['share']:.3f} of {g['n']} loading ticks" if g["share"] is not None else "no loading while following"
        return Check(f"near goal while loading >= {exp.near_goal_loading:g}", ok, got)
    if isinstance(exp, ms.ExpectNoAwayFromStill):
        a = goal_figures(rec)["away_from_still"]
        ok = (a["loading"] == 0) == exp.no_reversing_from_still
        return Check("no reversing from a still, loading worker", ok,
                     f"{a['loading']} ticks loading, {a['harvest']} backing off to far while she picks")  # fmt: skip
    if isinstance(exp, ms.ExpectLockKept):
        n = lock_figures(rec)["lock_drops"]
        return Check("lock kept while she is in range", (n == 0) == exp.lock_kept, f"{n} drops")
    raise TypeError(f"unknown expectation {exp!r}")


def invariants_check(rec: Recorder) -> Check:
    """The check every run makes, expected or not: no safety invariant was broken
    (:mod:`agribot.control.monitor`). A run that breaks one does not exit 0."""
    broken = {k: n for k, n in _violations(rec.events).items() if n}
    detail = ", ".join(f"{k} on {n} ticks" for k, n in broken.items()) or "0 violations"
    return Check("no safety invariant violated", not broken, detail)


def check_all(rec: Recorder) -> list[Check]:
    """The mission's expectations, then :func:`invariants_check`."""
    return [*(check(rec, e) for e in rec.mission.expect), invariants_check(rec)]
