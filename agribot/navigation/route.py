"""Keeping one navigation goal: progress, people on the path, replanning, "unreachable".

:class:`RouteKeeper` is the logic behind the tree's ``NavigateTo`` behaviour, free of
py_trees so it can be tested with plain numbers. Per tick it takes the estimated position
and the world positions of the people in view and answers with a :class:`RouteStep`:

- ``arrived`` within ``ARRIVAL_AIM`` x ``arrival_tolerance`` of the path's end (aiming inside
  the tolerance leaves room for the stop and the pose error), or within the tolerance once
  no progress has been made for ``SETTLE`` seconds;
- ``waiting`` while a person stands within the keep-out of the path ahead: first give way
  for ``give_way`` seconds (a worker crossing the path passes), then replan round them at
  most once per ``replan_period``;
- ``unreachable`` when the static map has no path at once, or after no progress along the
  path (remaining length shrinking by ``PROGRESS_STEP``) for ``blocked_timeout`` seconds;
  the reason is kept for the event log. A plan that fails only because of people falls
  back to the map-only path, and the people on it are waited for (they move);
- ``running`` otherwise, with the path to track.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

XY = tuple[float, float]
PlannerFn = Callable[..., "np.ndarray | None"]
PROGRESS_STEP = 0.2  # [m] of remaining path that counts as progress
ARRIVAL_AIM = 0.5  # aim for this fraction of the arrival tolerance
SETTLE = 2.0  # [s] without progress inside the tolerance counts as arrived
AHEAD = 5.0  # [m] of path ahead checked for people
HYSTERESIS = 1.0  # [m] further ahead (and 0.3 x that wider) a person must be to stop blocking
CLEAR_TIME = 1.0  # [s] the path must stay clear this long before the robot moves on


@dataclass(frozen=True)
class RouteConfig:
    """Timings [s] and distances [m] of :class:`RouteKeeper`."""

    arrival_tolerance: float = 0.3
    blocked_timeout: float = 15.0
    replan_period: float = 1.0
    give_way: float = 2.0
    person_keep_out: float = 1.3  # robot-centre distance to a person that blocks the path


@dataclass(frozen=True)
class RouteStep:
    """One tick's answer: ``status`` running|waiting|arrived|unreachable, why, what to track."""

    status: str
    reason: str
    path: np.ndarray | None
    remaining: float  # [m] along the path (inf without one)
    replanned: bool = False


def project(path: np.ndarray, xy: np.ndarray) -> tuple[int, np.ndarray, float]:
    """Closest point of polyline ``path`` (N, 2) to ``xy``: (segment index, point, remaining length [m])."""
    if len(path) < 2:
        return 0, path[0], float(np.linalg.norm(path[0] - xy))
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    s = np.clip(((xy - path[:-1]) * seg).sum(1) / np.maximum(seg_len, 1e-9) ** 2, 0.0, 1.0)
    proj = path[:-1] + seg * s[:, None]
    i = int(np.argmin(np.linalg.norm(proj - xy, axis=1)))
    remaining = float(seg_len[i] * (1.0 - s[i]) + seg_len[i + 1 :].sum())
    return i, proj[i], remaining


def path_ahead(path: np.ndarray, xy: np.ndarray, horizon: float) -> np.ndarray:
    """The part of ``path`` from the projection of ``xy`` to ``horizon`` [m] further on, (K, 2)."""
    i, point, _ = project(path, xy)
    pts = [point]
    left = horizon
    for j in range(i + 1, len(path)):
        d = float(np.linalg.norm(path[j] - pts[-1]))
        if d >= left:
            pts.append(pts[-1] + (path[j] - pts[-1]) * (left / max(d, 1e-9)))
            break
        pts.append(path[j])
        left -= d
    return np.asarray(pts)


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` (P, 2) to the polyline ``path`` (K, 2)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(((points[:, None, :] - a[None]) * ab[None]).sum(-1) / np.maximum((ab**2).sum(-1), 1e-12), 0, 1)
    closest = a[None] + ab[None] * t[..., None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)


class RouteKeeper:
    """Plans to one goal and keeps the plan valid while driving (module docstring)."""

    def __init__(self, planner: PlannerFn, goal: XY, config: RouteConfig) -> None:
        self.planner, self.goal, self.config = planner, goal, config
        self.path: np.ndarray | None = None
        self.best = math.inf
        self.best_t = 0.0
        self.blocked_since: float | None = None
        self.clear_since: float | None = None
        self.last_replan = -math.inf
        self.failure = ""
        self.plans = 0

    def _plan(self, start: XY, avoid: Sequence[XY], fallback: bool = True) -> np.ndarray | None:
        self.plans += 1
        path = self.planner(start, self.goal, avoid=tuple(avoid))
        if path is None:
            self.failure = getattr(self.planner, "last_failure", "") or "the planner found no path"
            if avoid and fallback:  # people only block for a while: take the map's path and wait
                path = self.planner(start, self.goal, avoid=())
        return path

    def start(self, t: float, xy: XY, people: Sequence[XY] = ()) -> None:
        """Plan from ``xy`` [m] at time ``t`` [s], round the ``people`` in view (world [m])."""
        self.path = self._plan(xy, people)
        self.best, self.best_t = math.inf, t
        self.blocked_since, self.last_replan = None, t

    def update(self, t: float, xy: XY, people: Sequence[XY] = ()) -> RouteStep:
        """One tick at time ``t`` [s], estimated position ``xy`` and people positions [m]."""
        cfg = self.config
        if self.path is None:
            return RouteStep("unreachable", self.failure, None, math.inf)
        here = np.asarray(xy, dtype=float)
        to_end = float(np.linalg.norm(self.path[-1] - here))
        _, _, remaining = project(self.path, here)
        if remaining < self.best - PROGRESS_STEP:
            self.best, self.best_t = remaining, t
        if to_end <= cfg.arrival_tolerance * ARRIVAL_AIM or (
                to_end <= cfg.arrival_tolerance and t - self.best_t >= SETTLE):  # fmt: skip
            return RouteStep("arrived", "arrived", self.path, 0.0)
        replanned = False
        blocker = self._blocker(here, people)
        if blocker is not None:
            self.clear_since = None
            if self.blocked_since is None:
                self.blocked_since = t
            waited = t - self.blocked_since
            if waited >= cfg.give_way and t - self.last_replan >= cfg.replan_period:
                self.last_replan = t
                new = self._plan(xy, people, fallback=False)
                if new is not None:
                    self.path, replanned = new, True
                    self.best = project(new, here)[2]
                    waited_from, self.blocked_since = self.blocked_since, None  # judge the new path afresh
                    if self._blocker(here, people) is not None:
                        self.blocked_since = waited_from
        elif self.blocked_since is not None:  # clear: wait CLEAR_TIME (a track can blink out for a tick)
            self.clear_since = t if self.clear_since is None else self.clear_since
            if t - self.clear_since >= CLEAR_TIME:
                self.blocked_since = self.clear_since = None
        if t - self.best_t > cfg.blocked_timeout:
            why = (f"a person has blocked the path for {t - self.best_t:.0f} s" if blocker is not None
                   else f"no progress for {t - self.best_t:.0f} s")  # fmt: skip
            self.failure = f"blocked {remaining:.1f} m from the goal: {why}"
            return RouteStep("unreachable", self.failure, self.path, remaining)
        if self.blocked_since is not None:
            what = "giving way to" if t - self.blocked_since < cfg.give_way else "no way round"
            return RouteStep("waiting", f"{what} a person on the path", self.path, remaining, replanned)
        return RouteStep("running", f"{remaining:.1f} m to go", self.path, remaining, replanned)

    def _blocker(self, here: np.ndarray, people: Sequence[XY]) -> XY | None:
        """The first person within the keep-out of the path ahead, if any."""
        if not people or self.path is None:
            return None
        # Hysteresis: once blocked, the person must be clearly off the path before the robot
        # moves again, so position noise at the edge of the check cannot make it creep.
        extra = HYSTERESIS if self.blocked_since is not None else 0.0
        ahead = path_ahead(self.path, here, AHEAD + extra)
        pts = np.asarray(people, dtype=float).reshape(-1, 2)
        d = distance_to_polyline(pts, ahead)
        hit = np.nonzero(d < self.config.person_keep_out + 0.3 * extra)[0]
        return tuple(pts[hit[0]]) if len(hit) else None
