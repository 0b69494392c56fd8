"""Velocity smoother between the controllers and the safety governor (style.md: Nav2's
``velocity_smoother``): the commanded speed and turn rate change no faster than the robot's
acceleration limits, the acceleration no faster than the jerk limit, and tiny commands are
zero (deadband).

A follow controller's wanted speed is noisy: a centimetre of distance noise is a few cm/s of
Eq 16 output every tick, and a robot that follows that noise surges and eases several times a
second (issue 14: 4.9 acceleration reversals per second). So the forward speed passes three
stages before the jerk-limited ramp:

1. small changes of the wanted speed (within ``jump_band`` of the filtered one) are low-passed
   with time constant ``input_tau``; a large change (a new goal, a stop) passes at once;
2. the speed the robot ramps to (the *target*) is held while the filtered wanted speed stays
   within ``hold_band`` of it;
3. a target change against the direction of the last one (easing after speeding up, or the
   reverse) waits ``reverse_dwell`` seconds after that last change, unless it is larger than
   ``jump_band`` or a stop: a slowly drifting worker gives a staircase of same-signed steps,
   not an oscillation.

Open-loop like Nav2's default: the state is the last command *sent*, which the runtime reports
back with :meth:`VelocitySmoother.sent` after the governor -- so a stop the governor imposes is
where the smoother continues from. Stopping stays immediate where the governor demands it: the
smoother runs before it, never after.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
    elif (new < 0.0 <= value or new > 0.0 >= value) and target * new <= 0.0:
        # A rate left over from a cut (the ceiling fell faster than the ramp) carries the value
        # through zero although the target is not on that side: stop at zero instead (no
        # reversing from a worker the robot was only slowing down for).
        new, rate = 0.0, 0.0
    return new, rate


def coast_ceiling(left: float, dt: float, decel: float) -> float:
    """The speed ceiling [m/s] from which the robot, braking at ``decel`` [m/s²] one tick of
    ``dt`` [s] at a time, stands on the first tick its target is lost, ``left`` [s] from now.

    A target is lost on the first tick after ``left`` has run out (the tracker's checks are
    "older than", :meth:`~agribot.perception.tracking.PersonTracker.time_to_lost`): the ticks
    still fresh after this one are n = floor(left / dt), the robot may take n + 1 braking steps,
    and the ceiling is decel·dt·(n + 1). ``decel·(left + dt)`` agreed with it only when ``left``
    is a whole number of ticks; between ticks it let the last fresh tick keep up to one tick's
    braking too much, and the stop on the loss then cut past the limit (behaviour eval seed
    122100: 0.139 m/s to 0 in one tick). ``inf`` for an infinite ``left``, 0 for none."""
    if not math.isfinite(left):
        return math.inf
    if left < 0.0 or dt <= 0.0:
        return 0.0
    return decel * dt * (math.floor(left / dt + 1e-9) + 1)


@dataclass
class FallingCeiling:
    """One direction's governor ceiling [m/s] and how fast it falls (``fall`` [m/s²], low-passed;
    0 while it holds or rises)."""

    last: float = math.inf  # [m/s] the last tick's ceiling
    fall: float = 0.0

    def ahead(self, ceiling: float, dt: float, c: Smoothing) -> float:
        """The ceiling [m/s] ``c.ceiling_lookahead`` seconds on at its (low-passed) falling rate.

        A ceiling that falls -- someone walking into the robot's near radius, its braking envelope
        closing -- is met by a ramp that needs ``max_accel / max_jerk`` to build its deceleration;
        cut only to the ceiling of now, the ramp lags it and the ceiling then cuts the command
        by more than the acceleration limit in one tick. Cutting to where the ceiling is heading
        lets the ramp brake in time. A rising ceiling is used as it is."""
        if not math.isfinite(ceiling):
            self.last, self.fall = math.inf, 0.0
            return math.inf
        fall = max((self.last - ceiling) / dt, 0.0) if math.isfinite(self.last) else 0.0
        self.fall += (fall - self.fall) * (dt / (c.ceiling_tau + dt) if c.ceiling_tau > 0.0 else 1.0)
        self.last = ceiling
        return max(ceiling - self.fall * c.ceiling_lookahead, 0.0)


@dataclass
class VelocitySmoother:
    """Smooths (v [m/s], w [rad/s]) commands at the tick rate ``dt`` [s]."""

    cfg: Smoothing
    robot: Robot
    v: float = 0.0
    w: float = 0.0
    a: float = 0.0  # [m/s²] current acceleration of the command
    alpha: float = 0.0  # [rad/s²]
    wanted: float = 0.0  # [m/s] the low-passed wanted speed (stage 1)
    target: float = 0.0  # [m/s] the speed the ramp goes to (stages 2-3)
    _turn: float = 0.0  # sign of the last target change: +1 speeding up, -1 easing, 0 none yet
    _since_turn: float = math.inf  # [s] since the last target change
    _proposed: tuple[float, float] = (0.0, 0.0)  # the last smoothed command handed on
    forward: FallingCeiling = field(default_factory=FallingCeiling)  # the ceiling driving forward
    reverse: FallingCeiling = field(default_factory=FallingCeiling)  # ... and reversing
    cut: bool = False  # this tick's command was cut to the ceiling below where the ramp would have gone

    def _target(self, v: float, dt: float) -> float:
        """Stages 1-3: the speed [m/s] to ramp to for wanted speed ``v`` [m/s]."""
        c = self.cfg
        self._since_turn += dt
        if v == 0.0 or abs(v - self.wanted) > c.jump_band or v * self.wanted < 0.0:
            self.wanted = v  # a stop or a real change: no lag
        else:
            self.wanted += (v - self.wanted) * (dt / (c.input_tau + dt) if c.input_tau > 0.0 else 1.0)
        change = self.wanted - self.target
        if self.wanted != 0.0 and abs(change) <= c.hold_band and self.wanted * self.target > 0.0:
            return self.target  # within the band of the held speed: keep the ride steady
        big = abs(change) > c.jump_band or self.wanted == 0.0 or self.wanted * self.target < 0.0
        turn = 1.0 if change > 0.0 else -1.0
        if not big and turn == -self._turn and self._since_turn < c.reverse_dwell:
            return self.target  # a small change against the last one, too soon: wait
        if turn != self._turn:
            self._turn, self._since_turn = turn, 0.0
        self.target = self.wanted
        return self.target

    def smooth(self, v: float, w: float, dt: float, ceiling: float = math.inf,
               reverse_ceiling: float | None = None) -> tuple[float, float]:  # fmt: skip
        """The command to hand the governor for a desired (v, w) after ``dt`` [s].

        ``ceiling`` [m/s]: the most |v| the governor will let through now driving forward
        (:meth:`agribot.control.safety.SafetyGovernor.speed_limit`), ``reverse_ceiling`` reversing
        (None: the same). The wanted speed is cut to its direction's ceiling *before* smoothing,
        so a cap that moves with noisy perceived gaps is smoothed too, and the smoothed speed
        does not exceed the ceiling of the direction it is in (the governor then has nothing to
        cut) -- except while a positive ceiling falls faster than the robot may brake: then it
        brakes at the deceleration limit and the governor, whose own limits the ceiling plans
        with margin, has the last word. The two differ: a robot still driving forward while the
        controller already wants to back off brakes on its ramp instead of being cut to the
        reversing limit."""
        if not self.cfg.enabled or not (math.isfinite(v) and math.isfinite(w)) or dt <= 0.0:
            return v, w  # the governor refuses what cannot be smoothed
        r, c = self.robot, self.cfg
        back = ceiling if reverse_ceiling is None else reverse_ceiling
        ahead = (self.forward.ahead(ceiling, dt, c), self.reverse.ahead(back, dt, c))
        lim = ahead[1] if v < 0.0 else ahead[0]
        if abs(v) > lim:
            v = math.copysign(max(lim, 0.0), v)
        if abs(v) < c.deadband:
            v = 0.0
        target = self._target(v, dt)
        decel = c.decel_limit(r.max_accel)
        sv, self.a = _step(target, self.v, self.a, r.max_accel, decel, c.max_jerk, dt)
        now = back if sv < 0.0 else ceiling
        self.cut = math.isfinite(now) and abs(sv) > now
        if self.cut:  # the filter lags a falling ceiling: follow it, braking at most at the limit
            # The ceiling is a plan with margin (the governor's profiles at a share of their
            # deceleration, people a little nearer): when a perceived gap jumps on a profile's steep
            # end it may fall faster than the robot can brake, yet the governor's own limit is still
            # above the ramp's floor. Braking at the limit then keeps the ride smooth; the governor
            # still cuts whatever its rules do not let through.
            # A ceiling of zero (stop) is followed at once.
            floor = abs(self.v) - decel * dt if self.v * sv > 0.0 and now > 0.0 else 0.0
            sv = math.copysign(max(now, floor, 0.0), sv)
            # The cut is the ceiling's, not a slope the ramp chose: keep at most the deceleration
            # limit as the ramp's rate, so it does not carry the cut on past the ceiling.
            self.a = max(min((sv - self.v) / dt, decel), -decel)
        sw, self.alpha = _step(w, self.w, self.alpha, r.max_yaw_accel, r.max_yaw_accel, c.max_yaw_jerk, dt)
        self._proposed = (sv, sw)
        return sv, sw

    def sent(self, v: float, w: float) -> None:
        """The governed command (v, w) that went to the actuator: the smoother continues from
        it. Where the governor changed the smoothed command (a stop, a cap), the command's
        rate of change starts again from zero there: no memory of a slope nobody drove; a
        stop also resets the held target, so the robot starts again from what it wants now."""
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0  # the governor stopped the robot
        if v != self._proposed[0]:
            self.a = 0.0
            if v == 0.0:
                self.target = self.wanted = 0.0
        if w != self._proposed[1]:
            self.alpha = 0.0
        self.v, self.w = v, w
