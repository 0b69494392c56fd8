"""Following control: distance goal (seed 000 Eq 15), PID on distance (Eq 16), pure pursuit (Eq 17)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from agribot.config.robot import Following
from agribot.core.vocabulary import NEAR_ACTIVITIES


def follow_distance_goal(activity: str | None, robot_length: float, cfg: Following) -> float:
    """Seed 000 Eq 15: d_goal = 1.4 + L/2 while harvesting, 0.4 + L/2 in transition/loading [m].

    Walking, standing and unknown activity keep the far distance: the safe default.
    """
    offset = cfg.near_offset if activity in NEAR_ACTIVITIES else cfg.far_offset
    return offset + robot_length / 2.0


@dataclass
class PID:
    """PID on the distance error eta = d - d_goal (seed 000 Eq 16), with anti-windup.

    v = Kp eta + Ki integral(eta dt) + Kd d(eta)/dt, clamped to [out_min, out_max]; the
    integral only accumulates while the output is not saturated (conditional integration).
    """

    kp: float
    ki: float
    kd: float
    out_min: float
    out_max: float
    integral: float = 0.0
    prev: float | None = None

    def reset(self) -> None:
        self.integral, self.prev = 0.0, None

    def step(self, eta: float, dt: float) -> float:
        """One update with error ``eta`` [m] after ``dt`` [s]; returns v [m/s]."""
        deriv = 0.0 if self.prev is None or dt <= 0 else (eta - self.prev) / dt
        self.prev = eta
        candidate = self.integral + eta * dt
        raw = self.kp * eta + self.ki * candidate + self.kd * deriv
        out = min(max(raw, self.out_min), self.out_max)
        if out == raw:  # not saturated: accept the integral step
            self.integral = candidate
        return out


def pure_pursuit_omega(v: float, eta: float, x: float, y: float, kp: float,
                       eta_min: float = 0.05) -> float:  # fmt: skip
    """Seed 000 Eq 17: theta = atan(Y/X), omega = 2 (v / eta) sin(theta) [rad/s].

    With Eq 16 alone v ~ Kp eta, so v/eta ~ Kp > 0. We keep that meaning under the guards:
    the ratio is taken in magnitude (so a robot that reverses because it is too close, or
    whose speed includes feed-forward, still turns *towards* the target), is at least Kp
    (the eta -> 0 limit, so the robot keeps facing a worker who steps sideways) and at most
    2 Kp. ``atan2`` keeps the bearing right for targets beside or behind the robot.
    """
    theta = math.atan2(y, x)
    ratio = abs(v / eta) if abs(eta) >= eta_min else kp
    ratio = min(max(ratio, kp), 2.0 * kp)
    return 2.0 * ratio * math.sin(theta)


RETREAT_BAND = 0.3  # [m] inside a far goal before backing off to it: noise around the goal never reverses
RETREAT_DWELL = 1.0  # [s] ... held this long once the robot has waited at that goal: her target point jumping
#   closer as she turns to load is no back-off (a goal not reached yet since it was set: at once)
FEEDFORWARD_TAU = 1.0  # [s] time constant of the feed-forward speed's low-pass
CREEP = 0.06  # [m/s] the least forward speed outside the goal's band (above the smoother's deadband)


@dataclass
class FollowController:
    """Drives towards a target at (X, Y) in the robot frame, holding ``d_goal``."""

    cfg: Following
    max_speed: float
    max_reverse: float
    robot_length: float = 1.2  # L [m], for the near stand-off of Eq 15

    def __post_init__(self) -> None:
        self.pid = PID(self.cfg.kp, self.cfg.ki, self.cfg.kd, -self.max_reverse, self.max_speed)
        self._ff = 0.0  # [m/s] low-passed feed-forward speed
        self._retreat_for = 0.0  # [s] the back-off's condition has held this long
        self._d_goal = math.nan  # [m] the last call's goal
        self._at_goal = False  # the robot has been within RETREAT_BAND of that goal since it was set
        self._found_again = False  # the goal is the first since a reset (her track lost, or not followed)

    @property
    def reverse_below(self) -> float:
        """[m] the robot reverses only when its target is closer than this: the near stand-off
        of Eq 15 less ``cfg.reverse_margin`` (she stepped towards the robot)."""
        return self.cfg.near_offset + self.robot_length / 2.0 - self.cfg.reverse_margin

    def reset(self) -> None:
        self.pid.reset()
        self._ff = 0.0
        self._retreat_for = 0.0
        self._d_goal = math.nan
        self._at_goal = False
        self._found_again = True

    def command(self, x: float, y: float, d_goal: float, dt: float, radial_speed: float = 0.0,
                may_reverse: bool = False) -> tuple[float, float, float]:  # fmt: skip
        """(v [m/s], omega [rad/s], eta [m]) for a target at robot-frame (x, y) [m].

        ``radial_speed`` [m/s] is the target's own speed away from the robot (Kalman
        estimate); with ``cfg.feedforward`` it is added to Eq 16's output so a walking
        worker is followed without the steady lag of a pure PID (eta = v / Kp); it is
        low-passed (``FEEDFORWARD_TAU``), and Eq 16 acts on eta less ``cfg.distance_deadband``. The robot
        reverses only inside the near stand-off (:attr:`reverse_below`), or, with ``may_reverse``,
        to back off to a far ``d_goal`` it is more than ``RETREAT_BAND`` inside of: at once while
        it has not been within that band of the goal since the goal was set (the near goal
        released), after ``RETREAT_DWELL`` once it has (her target point moves closer as she turns
        towards the robot to load, before any recogniser can tell: a back-off then would be backing
        away from her) -- and never for the first goal after a reset (:meth:`reset`: her track was
        lost, e.g. crouched behind the row, or she was not followed), until the goal changes: her
        rising from the crouch to turn and load is often what shows her again (eval seeds 133860,
        134292, 134658: the back-off began the tick her track was found again, and she turned to
        load 0.2-0.9 s later; tune seeds 0-179 of the harvest family: ticks moving away from a
        loading worker 5 -> 0, harvest stand-off median 0.150 -> 0.159 m; a 3 s dwell instead: 11
        such ticks, the back-off then starting into her turn, as a 1 s one did).
        """
        d = math.hypot(x, y)
        eta = d - d_goal
        band = self.cfg.distance_deadband
        # Within +-band of the goal there is nothing to correct: the robot just matches her speed
        # (no limit cycle of "a little closer, stop, a little closer" round a slowly drifting worker).
        v = self.pid.step(math.copysign(max(abs(eta) - band, 0.0), eta), dt)
        ff = max(radial_speed, 0.0) if self.cfg.feedforward else 0.0
        self._ff += (ff - self._ff) * min(dt / FEEDFORWARD_TAU, 1.0)  # the Kalman speed, low-passed
        if self.cfg.feedforward:
            # Full feed-forward from the goal outwards, fading to none 2 bands too close: no switch
            # for distance noise to toggle, and never feed forward when clearly too close.
            share = min(max((eta + 2.0 * band) / (2.0 * band), 0.0), 1.0) if band > 0 else float(eta > 0.0)
            v = min(max(v + share * self._ff, -self.max_reverse), self.max_speed)
        if eta > band and self.cfg.approach_decel > 0.0:
            # Never slower than the constant-deceleration profile that stops at the goal's band:
            # Eq 16's exponential tail alone spends a whole loading closing the last 20 cm.
            v = max(v, min(math.sqrt(2.0 * self.cfg.approach_decel * (eta - band)), self.max_speed))
        if eta > band and 0.0 < v < CREEP:
            v = CREEP  # close the last centimetres to the goal instead of stalling short of it
        if not abs(d_goal - self._d_goal) < 0.05:
            if not math.isnan(self._d_goal):
                self._found_again = False  # the goal changed while following her: back-offs as usual
            self._at_goal = False  # a new goal (or the first tick): not reached yet
        self._d_goal = d_goal
        self._at_goal = self._at_goal or eta >= -RETREAT_BAND
        retreat = may_reverse and eta < -RETREAT_BAND
        self._retreat_for = self._retreat_for + dt if retreat else 0.0
        settled = (not self._at_goal or self._retreat_for >= RETREAT_DWELL - 1e-9) and not self._found_again
        if v < 0.0 and d > self.reverse_below and not (retreat and settled):
            # Too close for the far goal but not inside the near stand-off: wait for her to move
            # on instead of backing away from a worker who loads or picks right there (unless the
            # tree says she is surely picking again and the robot is well inside the far goal: at
            # once if it has not reached that goal yet, else after RETREAT_DWELL).
            v = 0.0
        omega = pure_pursuit_omega(v, eta, x, y, self.cfg.kp)
        # Turn on the spot towards a target far off the heading rather than drive away.
        if abs(math.atan2(y, x)) > math.radians(60):
            v = 0.0
            omega = math.copysign(min(1.0, abs(omega) + 0.5), math.atan2(y, x))
        return v, omega, eta
