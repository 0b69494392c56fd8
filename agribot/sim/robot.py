"""A differential-drive robot: (v, omega) commands with speed and acceleration limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot.mission import Robot


@dataclass(frozen=True)
class RobotState:
    """True robot state: pose (x, y [m], heading [rad]) and body rates (v [m/s], w [rad/s])."""

    x: float
    y: float
    heading: float
    v: float
    w: float


class SimRobot:
    """Unicycle kinematics; commands are rate-limited by the robot's acceleration limits."""

    def __init__(self, spec: Robot) -> None:
        self.spec = spec
        x, y, h = spec.pose
        self.state = RobotState(x, y, h, 0.0, 0.0)
        self._outline = outline_points(spec.length, spec.width)

    def step(self, v_cmd: float, w_cmd: float, dt: float) -> RobotState:
        """Apply a command for ``dt`` [s]; returns the new true state."""
        s, spec = self.state, self.spec
        v_cmd = min(max(v_cmd, -spec.max_reverse), spec.max_speed)
        w_cmd = min(max(w_cmd, -spec.max_yaw_rate), spec.max_yaw_rate)
        dv = min(max(v_cmd - s.v, -spec.max_accel * dt), spec.max_accel * dt)
        dw = min(max(w_cmd - s.w, -spec.max_yaw_accel * dt), spec.max_yaw_accel * dt)
        v, w = s.v + dv, s.w + dw
        h_mid = s.heading + 0.5 * w * dt
        x = s.x + v * dt * math.cos(h_mid)
        y = s.y + v * dt * math.sin(h_mid)
        heading = math.atan2(math.sin(s.heading + w * dt), math.cos(s.heading + w * dt))
        self.state = RobotState(x, y, heading, v, w)
        return self.state

    def stop(self) -> None:
        """Emergency halt of the simulated base (the fail-safe's stop command)."""
        s = self.state
        self.state = RobotState(s.x, s.y, s.heading, 0.0, 0.0)

    def footprint(self, state: RobotState | None = None) -> np.ndarray:
        """Points on the outline of the robot's rectangle in the world frame, shape (N, 2)."""
        s = state or self.state
        local = self._outline
        c, sn = math.cos(s.heading), math.sin(s.heading)
        return np.stack([s.x + c * local[:, 0] - sn * local[:, 1], s.y + sn * local[:, 0] + c * local[:, 1]], 1)


def outline_points(length: float, width: float, samples: int = 3) -> np.ndarray:
    """Points on a length x width rectangle centred at the origin (x forward), shape (N, 2)."""
    half_l, half_w = length / 2.0, width / 2.0
    xs = np.linspace(-half_l, half_l, samples + 2)
    ys = np.linspace(-half_w, half_w, samples)
    return np.concatenate([
        np.stack([xs, np.full_like(xs, half_w)], 1),
        np.stack([xs, np.full_like(xs, -half_w)], 1),
        np.stack([np.full_like(ys, half_l), ys], 1),
        np.stack([np.full_like(ys, -half_l), ys], 1),
    ])  # fmt: skip
