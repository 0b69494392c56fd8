"""Pure-pursuit path tracking for navigation and return (straight or planned polylines)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot.mission import Navigation
from agribot.navigation.localisation import PoseEstimate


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


@dataclass
class PathTracker:
    """Pure pursuit along a polyline with a slow final approach and an arrival tolerance."""

    cfg: Navigation
    max_yaw_rate: float

    def command(self, path: np.ndarray, pose: PoseEstimate) -> tuple[float, float, float]:
        """(v [m/s], omega [rad/s], distance to the goal [m]) to follow ``path`` (N, 2)."""
        xy = np.array([pose.x, pose.y])
        goal_dist = float(np.linalg.norm(path[-1] - xy))
        if goal_dist <= self.cfg.arrival_tolerance:
            return 0.0, 0.0, goal_dist
        target = lookahead_point(path, xy, self.cfg.lookahead)
        dx, dy = target - xy
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        alpha = math.atan2(ly, lx)
        ld = max(math.hypot(lx, ly), 1e-3)
        speed = self.cfg.cruise_speed
        if goal_dist < self.cfg.approach_radius:
            frac = goal_dist / self.cfg.approach_radius
            slow = self.cfg.approach_speed
            speed = max(slow * 0.5, min(speed, slow + frac * (speed - slow)))
        if abs(alpha) > math.radians(50):  # turn in place first
            return 0.0, math.copysign(self.max_yaw_rate * 0.8, alpha), goal_dist
        curvature = 2.0 * math.sin(alpha) / ld
        speed = min(speed, self.max_yaw_rate / max(abs(curvature), 1e-6))
        return speed, speed * curvature, goal_dist
