"""Person tracks with stable ids and a Kalman-smoothed following point (filterpy).

Each detection becomes an :class:`Observation` (robot-frame skeleton, its following point and
that point in the world frame). Tracks live in the world frame so the robot's own motion
does not look like people moving. Association is a gated assignment (Hungarian, SciPy) on
distance to each track's predicted position. A track's following point is smoothed by a
constant-velocity Kalman filter with innovation gating; while unobserved it coasts, and
after ``lost_after`` seconds without a following point its target is *lost* (the robot must
stop). Tracks outside the camera's view are kept much longer than tracks that should be
visible but are not, since no detection is expected for them.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from agribot.navigation.localisation import PoseEstimate


@dataclass(frozen=True)
class TrackerConfig:
    """Gates [m], speeds [m/s] and lifetimes [s] of the tracker."""

    gate: float = 0.8  # association gate at zero elapsed time
    gate_growth: float = 1.4  # walking speed: the gate grows by this times the time unseen
    gate_max: float = 25.0  # a person unseen for long may be anywhere they could have walked
    point_sigma: float = 0.06  # following-point measurement noise
    accel_sigma: float = 1.0  # white-noise acceleration of a walking person [m/s^2]
    outlier_sigmas: float = 4.0  # reject KF updates beyond this many innovation sigmas
    lost_after: float = 1.0  # target lost after this long without a following point
    drop_in_view: float = 4.0  # delete a visible-but-undetected track after this
    drop_out_of_view: float = 120.0  # delete an out-of-view track after this
    confirm_hits: int = 2


@dataclass(frozen=True)
class Observation:
    """One detected person in this tick.

    ``skeleton`` (17, 4) robot frame; ``point`` (3,) robot-frame following point or None;
    ``world`` (2,) world position used for association (the following point when present,
    else the mean of visible joints); ``person`` is the simulator's ground-truth index.
    """

    skeleton: np.ndarray
    point: np.ndarray | None
    world: np.ndarray
    person: int = -1


@dataclass
class Track:
    """A person followed over time."""

    id: int
    kf: KalmanFilter
    born: float
    last_seen: float  # any detection [s]
    last_point: float  # last following-point update [s]
    skeleton: np.ndarray
    hits: int = 1
    last_person: int = -1  # ground truth of the latest detection (evaluation only)
    person_votes: Counter[int] = field(default_factory=Counter)

    @property
    def position(self) -> np.ndarray:
        """Smoothed world position (x, y) [m]."""
        return self.kf.x[[0, 2]].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.kf.x[[1, 3]].copy()

    @property
    def person(self) -> int:
        """Ground-truth person this track has mostly been (for evaluation only)."""
        return self.person_votes.most_common(1)[0][0] if self.person_votes else -1


def robot_to_world(point: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    """Robot-frame (X forward, Y left) [m] -> world (x, y) [m] under ``pose``."""
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    return np.array([pose.x + c * point[0] - s * point[1], pose.y + s * point[0] + c * point[1]])


def world_to_robot(xy: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    """World (x, y) [m] -> robot frame (X forward, Y left) [m]."""
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    dx, dy = xy[0] - pose.x, xy[1] - pose.y
    return np.array([c * dx + s * dy, -s * dx + c * dy])


class PersonTracker:
    """Multi-person tracker; ``update`` once per tick."""

    def __init__(self, config: TrackerConfig, tick: float) -> None:
        self.config = config
        self.tick = tick
        self.tracks: dict[int, Track] = {}
        self._next_id = 1
        self._F = np.array([[1, tick, 0, 0], [0, 1, 0, 0], [0, 0, 1, tick], [0, 0, 0, 1]], float)
        q = Q_discrete_white_noise(dim=2, dt=tick, var=config.accel_sigma**2)
        self._Q = np.zeros((4, 4))
        self._Q[:2, :2] = q
        self._Q[2:, 2:] = q
        self._H = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
        self._R = np.eye(2) * config.point_sigma**2

    def _new_kf(self, xy: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([xy[0], 0.0, xy[1], 0.0])
        kf.F, kf.Q, kf.H, kf.R = self._F, self._Q, self._H, self._R
        kf.P = np.diag([0.1, 1.0, 0.1, 1.0])
        return kf

    def update(
        self, t: float, observations: list[Observation], in_view: Callable[[np.ndarray], bool]
    ) -> list[int]:
        """Predict every track to ``t``, associate ``observations``, update and prune.

        ``in_view(xy) -> bool`` says whether a world point should be visible to the camera.
        Returns the ids of tracks deleted this tick.
        """
        cfg = self.config
        for tr in self.tracks.values():
            if t - tr.last_point > cfg.lost_after:
                tr.kf.x[[1, 3]] = 0.0  # unobserved people are assumed to have stopped
            tr.kf.predict()
        ids = list(self.tracks)
        matched: dict[int, int] = {}
        if ids and observations:
            cost = np.full((len(ids), len(observations)), 1e6)
            for i, tid in enumerate(ids):
                tr = self.tracks[tid]
                gate = min(cfg.gate + cfg.gate_growth * (t - tr.last_seen), cfg.gate_max)
                pos = tr.position
                for j, ob in enumerate(observations):
                    d = float(np.hypot(*(ob.world - pos)))
                    if d <= gate:
                        cost[i, j] = d
            rows, cols = linear_sum_assignment(cost)
            matched = {int(c): ids[r] for r, c in zip(rows, cols, strict=True) if cost[r, c] < 1e6}
        for j, ob in enumerate(observations):
            tid = matched.get(j)
            if tid is None:
                tid = self._next_id
                self._next_id += 1
                last_point = t if ob.point is not None else -math.inf
                self.tracks[tid] = Track(tid, self._new_kf(ob.world), t, t, last_point, ob.skeleton)
            else:
                tr = self.tracks[tid]
                tr.hits += 1
                tr.last_seen = t
                tr.skeleton = ob.skeleton
                if ob.point is not None:
                    y = ob.world - self._H @ tr.kf.x
                    s = self._H @ tr.kf.P @ self._H.T + self._R
                    m2 = float(y @ np.linalg.solve(s, y))
                    if m2 <= cfg.outlier_sigmas**2 or t - tr.last_point > cfg.lost_after:
                        if m2 > cfg.outlier_sigmas**2:  # re-acquired after a gap: reset
                            tr.kf = self._new_kf(ob.world)
                        else:
                            tr.kf.update(ob.world)
                        tr.last_point = t
            self.tracks[tid].person_votes[ob.person] += 1
            self.tracks[tid].last_person = ob.person
        dropped = []
        for tid, tr in list(self.tracks.items()):
            unseen = t - tr.last_seen
            limit = cfg.drop_in_view if in_view(tr.position) else cfg.drop_out_of_view
            if unseen > limit or (tr.hits < cfg.confirm_hits and unseen > 0.5):
                del self.tracks[tid]
                dropped.append(tid)
        return dropped

    def target_ok(self, tid: int | None, t: float) -> bool:
        """Whether track ``tid`` has a following point fresh enough to drive to."""
        tr = self.tracks.get(tid) if tid is not None else None
        return tr is not None and t - tr.last_point <= self.config.lost_after

    def confirmed(self) -> list[Track]:
        return [tr for tr in self.tracks.values() if tr.hits >= self.config.confirm_hits]
