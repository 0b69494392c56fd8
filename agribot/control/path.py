"""Pure-pursuit path tracking for navigation and return along planned polylines."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from agribot.config.robot import Navigation, Safety
from agribot.control.safety import outline_distance
from agribot.core import frames
from agribot.navigation.localisation import PoseEstimate
from agribot.navigation.route import ARRIVAL_AIM


def lookahead_point(path: np.ndarray, xy: np.ndarray, lookahead: float) -> np.ndarray:
    """The point ``lookahead`` [m] further along polyline ``path`` (N, 2) than the closest point."""
    if len(path) == 1:
        return path[0]
    seg = np.diff(path, axis=0)
    seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-9)
    rel = xy - path[:-1]
    s = np.clip((rel * seg).sum(1) / seg_len**2, 0.0, 1.0)
    proj = path[:-1] + seg * s[:, None]
    i = int(np.argmin(np.linalg.norm(proj - xy, axis=1)))
    remaining = lookahead
    point = proj[i]
    while i < len(seg):
        to_end = float(np.linalg.norm(path[i + 1] - point))
        if to_end >= remaining:
            return point + (path[i + 1] - point) * (remaining / max(to_end, 1e-9))
        remaining -= to_end
        point = path[i + 1]
        i += 1
    return path[-1]


def corners_ahead(path: np.ndarray, xy: np.ndarray, window: float) -> list[tuple[float, float]]:
    """The vertices of ``path`` (N, 2) within ``window`` [m] ahead of the projection of ``xy``:
    (distance along the path [m], absolute heading change there [rad]) each."""
    if len(path) < 3:
        return []
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    rel = xy - path[:-1]
    s = np.clip((rel * seg).sum(1) / np.maximum(seg_len, 1e-9) ** 2, 0.0, 1.0)
    proj = path[:-1] + seg * s[:, None]
    i = int(np.argmin(np.linalg.norm(proj - xy, axis=1)))
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    out, run = [], float(seg_len[i] * (1.0 - s[i]))
    for j in range(i + 1, len(seg)):
        if run > window:
            break
        if seg_len[j] < 1e-9:
            continue
        d = heading[j] - heading[j - 1]
        out.append((run, abs(frames.wrap_angle(d))))
        run += float(seg_len[j])
    return out


@dataclass
class PathTracker:
    """Pure pursuit along a polyline, speed regulated by curvature, people, obstacles and the goal.

    Speed limits, the smallest wins [m/s]:
    - corners (polyline vertices within ``curve_window`` m, e.g. headland turns): pure
      pursuit rounds a vertex of heading change Δψ on a radius of about
      L_d / (2 sin(Δψ/2)), so the speed there is v_c = sqrt(a_lat · L_d / (2 sin(Δψ/2)))
      and now v <= sqrt(v_c² + 2 a_brake d) at distance d before it;
    - people (robot-frame (X, Y) [m], outline distance d): v <= v_near + (v_cruise - v_near)
      · clip((d - near_radius) / slow_band, 0, 1) -- a ramp down to the safety envelope's
      near-people speed (seed 002: 0.2 m/s) instead of the governor's hard cap;
    - obstacles (with a clearance map; c the smallest clearance of the robot's outline):
      the same ramp over ``obstacle_band`` from ``obstacle_margin`` outward;
    - final approach: linear from ``cruise_speed`` at ``approach_radius`` to
      ``approach_speed`` at the goal, never below half of it before arrival; the tracker
      stops inside ``ARRIVAL_AIM`` x ``arrival_tolerance`` (route.py).
    Lookahead L_d = clip(lookahead · v / v_cruise, min_lookahead, lookahead); pure pursuit
    curvature 2 sin α / L_d (PythonRobotics), ω = v · curvature, v <= ω_max / |curvature|.
    Heading errors beyond ``turn_in_place`` turn on the spot until back within
    ``turn_done``.
    """

    cfg: Navigation
    max_yaw_rate: float
    safety: Safety = Safety()
    robot_length: float = 1.2
    robot_width: float = 0.7
    clearance: Callable[[np.ndarray], np.ndarray] | None = None
    lateral_accel: float = 0.3  # a_lat [m/s^2]
    brake_accel: float = 0.4  # a_brake [m/s^2]
    curve_window: float = 4.0  # [m]
    slow_band: float = 2.5  # [m]
    obstacle_band: float = 0.3  # [m]
    min_lookahead: float = 0.6  # [m]
    turn_in_place: float = math.radians(50)
    turn_done: float = math.radians(20)
    _turning: bool = field(default=False, repr=False)

    def speed_limit(self, path: np.ndarray, pose: PoseEstimate, goal_dist: float,
                    people: Sequence[tuple[float, float]] = ()) -> float:  # fmt: skip
        """The regulated speed [m/s] before the pure-pursuit yaw-rate limit (class docstring)."""
        cfg, s = self.cfg, self.safety
        xy = np.array([pose.x, pose.y])
        speed = cfg.cruise_speed
        if goal_dist < cfg.approach_radius:
            frac = goal_dist / cfg.approach_radius
            slow = min(cfg.approach_speed, cfg.cruise_speed)
            speed = max(slow * 0.5, min(speed, slow + frac * (speed - slow)))
        for d, turn in corners_ahead(path, xy, self.curve_window):
            if turn > 1e-3:
                radius = self.cfg.lookahead / (2.0 * math.sin(min(turn, math.pi) / 2.0))
                v_c = math.sqrt(self.lateral_accel * radius)
                speed = min(speed, math.sqrt(v_c**2 + 2.0 * self.brake_accel * d))
        near = min(s.near_speed, cfg.cruise_speed)
        for px, py in people:
            d = outline_distance(px, py, self.robot_length, self.robot_width)
            speed = min(speed, near + (cfg.cruise_speed - near) * min(max((d - s.near_radius) / self.slow_band,
                                                                              0.0), 1.0))  # fmt: skip
        if self.clearance is not None:
            c = float(self.clearance(self._outline(pose)).min())
            speed = min(speed, near + (cfg.cruise_speed - near) * min(max((c - s.obstacle_margin) / self.obstacle_band,
                                                                              0.0), 1.0))  # fmt: skip
        return max(speed, 0.0)

    def _outline(self, pose: PoseEstimate) -> np.ndarray:
        """World points (12, 2) [m] on the robot's rectangle at ``pose``."""
        hl, hw = self.robot_length / 2.0, self.robot_width / 2.0
        local = np.array([[-hl, -hw], [0, -hw], [hl, -hw], [hl, 0], [hl, hw], [0, hw], [-hl, hw], [-hl, 0],
                          [hl / 2, hw], [hl / 2, -hw], [-hl / 2, hw], [-hl / 2, -hw]])  # fmt: skip
        return np.stack(frames.robot_to_world(local[:, 0], local[:, 1], (pose.x, pose.y, pose.heading)), 1)

    def command(self, path: np.ndarray, pose: PoseEstimate,
                people: Sequence[tuple[float, float]] = ()) -> tuple[float, float, float]:  # fmt: skip
        """(v [m/s], omega [rad/s], distance to the goal [m]) to follow ``path`` (N, 2);
        ``people`` are robot-frame (X, Y) [m]."""
        xy = np.array([pose.x, pose.y])
        goal_dist = float(np.linalg.norm(path[-1] - xy))
        if goal_dist <= self.cfg.arrival_tolerance * ARRIVAL_AIM:
            self._turning = False
            return 0.0, 0.0, goal_dist
        speed = self.speed_limit(path, pose, goal_dist, people)
        ld = min(max(self.cfg.lookahead * speed / self.cfg.cruise_speed, self.min_lookahead), self.cfg.lookahead)
        target = lookahead_point(path, xy, ld)
        dx, dy = target - xy
        lx, ly = frames.unrotate(dx, dy, pose.heading)
        alpha = math.atan2(ly, lx)
        dist = max(math.hypot(lx, ly), 1e-3)
        limit = self.turn_done if self._turning else self.turn_in_place
        self._turning = abs(alpha) > limit
        if self._turning:
            return 0.0, math.copysign(self.max_yaw_rate * 0.8, alpha), goal_dist
        curvature = 2.0 * math.sin(alpha) / dist
        speed = min(speed, self.max_yaw_rate / max(abs(curvature), 1e-6))
        return speed, speed * curvature, goal_dist
