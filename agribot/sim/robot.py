"""A differential-drive robot: (v, omega) commands with speed and acceleration limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot.config.robot import Robot
from agribot.core import frames
from agribot.core.world import outline_points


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
        return np.stack(frames.robot_to_world(local[:, 0], local[:, 1], (s.x, s.y, s.heading)), 1)
