"""Navigation figures of a finished run (``metrics.json`` → ``navigation``).

One *leg* per span of ``navigate`` or ``return`` mode. Per leg, all from ground truth:
- ``destination`` and its true position: the site, or for ``return`` the robot's true
  position on the tick navigation was first activated (seed 002 §2.3);
- ``outcome``: ``arrived`` / ``unreachable`` (from the mode change that ended the leg),
  ``interrupted`` (another command) or ``running`` (the mission ended first);
- ``arrival_error_m``: true distance robot centre → destination when it arrived;
- ``time_s``, ``driven_m`` (true track length), ``planned_m`` (first plan of the leg),
  ``shortest_m`` (shortest collision-free polyline from the leg's true start to where it
  stopped -- or to the destination if it did not arrive -- with no clearance preference:
  :meth:`GridPlanner.shortest_length`), ``path_ratio`` = driven / shortest, ``replans``;
- ``min_clearance_m`` (robot outline → solid boxes) and ``min_gap_m`` (outline → people).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agribot.navigation.planner import GridPlanner
from agribot.report.recorder import Recorder

NAV_MODES = ("navigate", "return")


def _finite(x: float) -> float | None:
    return round(float(x), 3) if math.isfinite(x) else None


def navigation_legs(rec: Recorder, planner: GridPlanner | None = None) -> list[dict[str, Any]]:
    """The legs of a run (module docstring), in time order."""
    s, m = rec.series, rec.mission
    modes = list(s.mode)
    if not any(mo in NAV_MODES for mo in modes):
        return []
    planner = planner or GridPlanner.from_mission(m)
    first_nav = next(i for i, mo in enumerate(modes) if mo == "navigate") if "navigate" in modes else None
    start_true = (float(s.x[first_nav]), float(s.y[first_nav])) if first_nav is not None else None
    site = m.target_site()
    changes = {e["t"]: e for e in rec.events if e["type"] == "mode_change"}
    legs = []
    i = 0
    n = len(modes)
    while i < n:
        if modes[i] not in NAV_MODES:
            i += 1
            continue
        j = i
        while j + 1 < n and modes[j + 1] == modes[i]:
            j += 1
        mode = modes[i]
        if mode == "navigate":
            name, dest = site or "", rec.sim.sites.get(site) if site else None
        else:
            name, dest = "nav_start", start_true
        end = changes.get(float(s.t[j + 1])) if j + 1 < n else None
        why = end["why"] if end else ""
        outcome = ("arrived" if "arrived" in why else "unreachable" if "unreachable" in why
                   else "interrupted" if end else "running")  # fmt: skip
        k = min(j + 1, n - 1)
        step = np.hypot(np.diff(s.x[i : k + 1]), np.diff(s.y[i : k + 1]))
        driven = float(step.sum())
        plans = [p for p in rec.plans if s.t[i] - 1e-6 <= p[0] <= s.t[j] + 1e-6]
        planned = float(np.linalg.norm(np.diff(plans[0][2], axis=0), axis=1).sum()) if plans else math.nan
        start = (float(s.x[i]), float(s.y[i]))
        # The reference ends where the robot stopped when it arrived (inside the tolerance), so
        # the ratio measures the route, not how close to the goal it stopped.
        end_xy = (float(s.x[k]), float(s.y[k])) if outcome == "arrived" else dest
        shortest = planner.shortest_length(start, end_xy) if end_xy is not None else math.inf
        err = math.hypot(s.x[k] - dest[0], s.y[k] - dest[1]) if dest is not None and outcome == "arrived" else math.nan
        legs.append({
            "mode": mode, "destination": name, "t_start": float(s.t[i]), "outcome": outcome,
            "why": why, "time_s": round(float(s.t[k] - s.t[i]), 2),
            "arrival_error_m": _finite(err), "driven_m": round(driven, 2), "planned_m": _finite(planned),
            "shortest_m": _finite(shortest),
            "path_ratio": _finite(driven / shortest) if math.isfinite(shortest) and shortest > 0.5 else None,
            "replans": max(len(plans) - 1, 0),
            "min_clearance_m": _finite(float(np.min(s.clearance[i:k + 1]))),
            "min_gap_m": _finite(float(np.min(s.min_gap[i:k + 1]))),
        })  # fmt: skip
        i = j + 1
    return legs


def navigation_metrics(rec: Recorder) -> dict[str, Any]:
    """Legs plus the worst figures over them (empty when the run never navigated)."""
    legs = navigation_legs(rec)
    if not legs:
        return {}
    errors = [leg["arrival_error_m"] for leg in legs if leg["arrival_error_m"] is not None]
    ratios = [leg["path_ratio"] for leg in legs if leg["path_ratio"] is not None and leg["outcome"] == "arrived"]
    clear = [leg["min_clearance_m"] for leg in legs if leg["min_clearance_m"] is not None]
    gaps = [leg["min_gap_m"] for leg in legs if leg["min_gap_m"] is not None]
    return {
        "legs": legs,
        "arrival_error_max_m": max(errors) if errors else None,
        "path_ratio_max": max(ratios) if ratios else None,
        "min_clearance_m": min(clear) if clear else None,
        "min_gap_m": min(gaps) if gaps else None,
        "unreachable": sum(leg["outcome"] == "unreachable" for leg in legs),
    }
