"""Velocity smoother between the controllers and the safety governor (style.md: Nav2's
``velocity_smoother``): the commanded speed and turn rate change no faster than the robot's
acceleration limits, the acceleration no faster than the jerk limit, and tiny commands are
zero (deadband); a steady speed is kept while the wanted one stays within ``hold_band`` of it
(noise in the target's speed does not make the robot surge and ease every tick). Open-loop
like Nav2's default: the state is the last command *sent*, which the runtime reports back with
:meth:`VelocitySmoother.sent` after the governor -- so a stop the governor imposes is where the
smoother continues from. Stopping stays immediate where the governor demands it: the smoother
runs before it, never after.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agribot.config.robot import Robot, Smoothing


def _step(target: float, value: float, rate: float, accel: float, decel: float, jerk: float,
          dt: float) -> tuple[float, float]:  # fmt: skip
    """One jerk-limited step of ``value`` towards ``target``; returns (value, rate).

    ``rate`` [unit/s] is the previous rate of change; it changes by at most ``jerk * dt`` per
    step, and stays within ``accel`` when moving away from zero or ``decel`` when moving towards it.
    The rate is also capped so that it can come down to zero by the target (no overshoot).
    """
    err = target - value
    toward_zero = abs(target) < abs(value) or target * value < 0.0
    limit = decel if toward_zero else accel
    # The fastest rate from which the jerk limit still brings the rate to zero by the target,
    # in steps of dt: r dt + r^2 / (2 jerk) <= |err|.
    brake = jerk * (-dt + math.sqrt(dt * dt + 2.0 * abs(err) / jerk))
    wanted = math.copysign(min(limit, brake), err)
    rate = min(max(wanted, rate - jerk * dt), rate + jerk * dt)
    new = value + rate * dt
    if (target - new) * err <= 0.0:  # reached or crossed the target: land on it
        new, rate = target, 0.0
    return new, rate


@dataclass
class VelocitySmoother:
    """Smooths (v [m/s], w [rad/s]) commands at the tick rate ``dt`` [s]."""

    cfg: Smoothing
    robot: Robot
    v: float = 0.0
    w: float = 0.0
    a: float = 0.0  # [m/s²] current acceleration of the command
    alpha: float = 0.0  # [rad/s²]
    _proposed: tuple[float, float] = (0.0, 0.0)  # the last smoothed command handed on

    def smooth(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """The command to hand the governor for a desired (v, w) after ``dt`` [s]."""
        if not self.cfg.enabled or not (math.isfinite(v) and math.isfinite(w)) or dt <= 0.0:
            return v, w  # the governor refuses what cannot be smoothed
        r, c = self.robot, self.cfg
        if abs(v) < c.deadband:
            v = 0.0
        elif abs(v - self.v) < c.hold_band and self.a == 0.0 and v * self.v > 0.0:
            v = self.v  # a change this small is noise in the target's speed: keep the ride steady
        decel = c.max_decel if c.max_decel is not None else r.max_accel
        sv, self.a = _step(v, self.v, self.a, r.max_accel, decel, c.max_jerk, dt)
        sw, self.alpha = _step(w, self.w, self.alpha, r.max_yaw_accel, r.max_yaw_accel, c.max_yaw_jerk, dt)
        self._proposed = (sv, sw)
        return sv, sw

    def sent(self, v: float, w: float) -> None:
        """The governed command (v, w) that went to the actuator: the smoother continues from
        it. Where the governor changed the smoothed command (a stop, a cap), the command's
        rate of change starts again from zero there: no memory of a slope nobody drove."""
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0  # the governor stopped the robot
        if v != self._proposed[0]:
            self.a = 0.0
        if w != self._proposed[1]:
            self.alpha = 0.0
        self.v, self.w = v, w
